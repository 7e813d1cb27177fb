// rtmsk analyze delay: which real-time cut-off to choose, measured on the
// lab's own trial (tools/delay_analysis.hpp).
#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli.hpp"
#include "common/error.hpp"
#include "common/text.hpp"
#include "tools/delay_analysis.hpp"

namespace rtmsk::cli {

int runAnalyze(const Flags& flags) {
    if (flags.getOperand(0) != "delay") throw Error("unknown analysis '" + flags.getOperand(0) + "' (rtmsk analyze --help lists them)");
    const bool quiet = flags.has("quiet");
    IkSetup setup;
    if (flags.has("setup")) setup = readIkSetup(flags.get("setup"));
    if (flags.has("model")) setup.modelFile = flags.get("model");
    if (flags.has("trc")) setup.markerFile = flags.get("trc");
    if (flags.has("tasks")) setup.tasks = readIkTaskSet(flags.get("tasks"));
    if (setup.modelFile.empty()) throw Error("give --setup <IK setup> or --model");
    DelayToolOptions options;
    DelayAnalysisOptions& o = options.analysis;
    const auto number = [&](const char* key, double& out) {
        if (flags.has(key)) out = getNumber(flags, key);
    };
    number("from", o.firstHz), number("to", o.lastHz), number("step", o.stepHz), number("reference-cutoff", o.referenceCutoffHz);
    if (!(o.firstHz > 0 && o.stepHz > 0 && o.lastHz >= o.firstHz)) throw Error("--from, --to and --step must give positive, increasing cut-offs");
    if (flags.has("c3d")) options.c3d = getC3dInputOptions(flags);
    options.externalLoadsFile = flags.get("external-loads");
    ProgressBar bar("ik");
    if (!quiet) options.progress = [&](int d, int t) { bar.update(d, t); };
    if (!quiet) std::fprintf(stderr, "IK of the trial once, then each real-time cut-off against the offline chain\n");
    const DelayToolRun run = runDelayTool(setup, options);
    if (!quiet) bar.finish();
    if (!quiet)
        for (const std::string& n : run.notes) std::fprintf(stderr, "%s\n", n.c_str());
    printWarnings(run.warnings, quiet);
    const std::vector<std::string> written = writeDelayOutputs(run, flags.get("out-dir"));
    const DelayAnalysis& a = run.analysis;
    if (!a.points.empty())
        std::printf("cut-offs %g to %g Hz%s\n", a.points.front().cutoffHz, a.points.back().cutoffHz,
                    a.points.back().cutoffHz + o.stepHz <= o.lastHz
                        ? (" (--to " + text::formatShortest(o.lastHz) + " asked; above a quarter of the " + text::formatShortest(a.frameRateHz) +
                           " Hz frame rate a cut-off is not measured)")
                              .c_str()
                        : "");
    std::printf("%s", makeDelaySummary(a, run.trialName).c_str());
    for (const std::string& w : written) std::printf("wrote %s\n", w.c_str());
    return 0;
}

}  // namespace rtmsk::cli
