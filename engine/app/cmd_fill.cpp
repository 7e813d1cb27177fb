// rtmsk fill: a trial's marker gaps filled (tools/gap_fill_tool.hpp).
#include <cstdio>

#include "cli.hpp"
#include "common/error.hpp"
#include "tools/gap_fill_tool.hpp"

namespace rtmsk::cli {

int runFill(const Flags& flags) {
    GapFillToolOptions options;
    if (flags.has("c3d")) options.c3d = getC3dInputOptions(flags);
    else if (flags.operands.empty()) throw Error("give the markers: rtmsk fill <markers.trc>, or --c3d <trial.c3d>");
    else options.trcFile = flags.getOperand(0);
    options.modelFile = flags.get("model");
    options.method = parseGapFillMethod(flags.get("method", "cluster"));
    if (flags.has("max-gap")) options.settings.maxGapS = getNumber(flags, "max-gap", 0, 60);
    const bool quiet = flags.has("quiet");
    const GapFillToolRun run = runGapFillTool(options);
    printWarnings(run.warnings, quiet);
    const MarkerTrajectories& m = run.original;
    int missing = 0, filled = 0;
    for (const MarkerGapReport& r : run.markers) {
        missing += r.missingFrames, filled += r.filledFrames;
        if (!quiet)
            std::printf("  %-20s %3d gap(s), %5d frames missing, %5d filled; the longest %.3f s\n", r.name.c_str(), r.gaps, r.missingFrames,
                        r.filledFrames, r.longestGapS);
    }
    std::printf("%s: %zu markers, %d frames; %zu with gaps: %d marker-frames missing, %d filled (%s, gaps up to %g s)\n",
                (options.c3d ? options.c3d->file : options.trcFile).c_str(), m.names.size(), m.getNumFrames(), run.markers.size(), missing, filled,
                toString(options.method), options.settings.maxGapS);
    for (const std::string& w : writeGapFillOutputs(run, options, flags.get("out"))) std::printf("wrote %s\n", w.c_str());
    return 0;
}

}  // namespace rtmsk::cli
