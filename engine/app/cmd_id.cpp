// rtmsk id: offline inverse dynamics, reproducing OpenSim's ID tool from its
// setup file, or from explicit flags.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli.hpp"
#include "common/error.hpp"
#include "tools/id_tool.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk::cli {

int runId(const Flags& flags) {
    if (flags.has("c3d") && flags.has("external-loads")) throw Error("give --external-loads or --c3d, not both");
    IdSetup setup;
    if (flags.has("setup")) setup = readIdSetup(flags.get("setup"));
    else if (!flags.has("model") || !flags.has("coordinates") || !flags.has("out"))
        throw Error("give --setup <file>, or --model, --coordinates and --out");
    if (flags.has("model")) setup.modelFile = flags.get("model");
    if (flags.has("coordinates")) setup.coordinatesFile = flags.get("coordinates");
    if (flags.has("external-loads")) setup.externalLoadsFile = flags.get("external-loads");
    if (flags.has("out")) setup.outputFile = flags.get("out");
    if (flags.has("cutoff") && !text::parseDoubleToken(flags.get("cutoff"), setup.cutoffHz))
        throw Error("--cutoff needs a number in Hz (negative: no filtering)");
    if (const auto tr = parseTimeRange(flags)) setup.timeRange = tr;
    const bool quiet = flags.has("quiet");
    IdToolOptions options;
    if (flags.has("c3d")) options.c3d = getC3dInputOptions(flags);
    options.normalize = flags.get("normalize", "none");
    if (flags.has("height") && !((options.heightM = getNumber(flags, "height")) > 0)) throw Error("--height needs the subject's height in metres");
    const IdToolRun run = runIdTool(setup, options);
    if (!quiet)
        for (const auto& n : run.notes) std::fprintf(stderr, "%s\n", n.c_str());
    if (!run.loadsDescription.empty()) std::fprintf(stderr, "external loads: %s\n", run.loadsDescription.c_str());
    printWarnings(run.warnings, quiet);
    const std::vector<std::string> written = writeIdOutputs(run, setup);
    const IdResult& r = run.result;
    const int nt = static_cast<int>(r.time.size());
    std::printf("frames: %d (%.3f to %.3f s), cut-off %s; solve %.2f us/frame\n", nt, r.time[0], r.time[nt - 1],
                setup.cutoffHz >= 0 ? (std::to_string(setup.cutoffHz) + " Hz").c_str() : "none", 1e6 * r.solveSeconds / nt);
    std::printf("wrote %s\nwrote %s (joint loads: %s)\n", written[0].c_str(), written[1].c_str(), run.jointLoadScale.description.c_str());
    return 0;
}

}  // namespace rtmsk::cli
