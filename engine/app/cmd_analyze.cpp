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

int runAnalyze(int argc, char** argv) {
    if (argc < 1 || std::string(argv[0]) != "delay") throw Error("usage: rtmsk analyze delay ... (rtmsk analyze --help)");
    const Flags flags = parseFlags(argc - 1, argv + 1, {"setup", "model", "trc", "tasks", "external-loads", "c3d", "axes", "bodies", "min-load",
                                                        "out-dir", "from", "to", "step", "reference-cutoff"},
                                   {"quiet"});
    const bool quiet = flags.has("quiet");
    IkSetup setup;
    if (flags.has("setup")) setup = readIkSetup(flags.get("setup"));
    if (flags.has("model")) setup.modelFile = flags.get("model");
    if (flags.has("trc")) setup.markerFile = flags.get("trc");
    if (flags.has("tasks")) setup.tasks = readIkTaskSet(flags.get("tasks"));
    if (setup.modelFile.empty()) throw Error("give --setup <IK setup> or --model");
    const Model model = loadOsimModel(setup.modelFile);
    DelayAnalysisOptions o;
    const auto number = [&](const char* key, double& out) {
        if (flags.has(key) && !text::parseDoubleToken(flags.get(key), out)) throw Error(std::string("--") + key + " needs a number");
    };
    number("from", o.firstHz), number("to", o.lastHz), number("step", o.stepHz), number("reference-cutoff", o.referenceCutoffHz);
    if (!(o.firstHz > 0 && o.stepHz > 0 && o.lastHz >= o.firstHz)) throw Error("--from, --to and --step must give positive, increasing cut-offs");

    MarkerTrajectories markers;
    std::unique_ptr<ExternalLoads> loads;
    std::string trial;
    if (flags.has("c3d")) {
        const C3dInput in = readC3dInput(flags, &model, quiet);
        markers = in.markers;
        if (in.trial.plates.empty()) throw Error(flags.get("c3d") + " has no force plates: the analysis compares joint moments");
        loads = std::make_unique<ExternalLoads>(&model, makePlateExternalLoads(in.plateBodies, flags.get("c3d")), in.grf);
        trial = std::filesystem::path(flags.get("c3d")).stem().string();
    } else {
        if (setup.markerFile.empty()) throw Error("give the markers: --setup, --trc or --c3d");
        if (!flags.has("external-loads")) throw Error("give --external-loads <xml> (or --c3d): the analysis compares joint moments");
        markers = readTrc(setup.markerFile);
        const ExternalLoadsSpec spec = readExternalLoads(flags.get("external-loads"));
        loads = std::make_unique<ExternalLoads>(&model, spec, readTable(spec.dataFile));
        trial = std::filesystem::path(setup.markerFile).stem().string();
    }
    IkTrialOptions ikOptions;
    ikOptions.settings.accuracy = setup.accuracy;
    ikOptions.settings.constraintWeight = setup.constraintWeight;
    ikOptions.tasks = setup.tasks;
    ikOptions.timeRange = setup.timeRange;
    ProgressBar bar("ik");
    const IkTrialResult ik = runIkTrial(model, markers, ikOptions, quiet ? ProgressCallback{} : [&](int d, int t) { bar.update(d, t); });
    if (!quiet) bar.finish();
    if (!quiet) std::fprintf(stderr, "sweeping the real-time cut-off from %g to %g Hz ...\n", o.firstHz, o.lastHz);
    const DelayAnalysis a = analyzeFilterDelay(model, ik, *loads, o);
    const std::string dir = flags.get("out-dir", trial + "_delay");
    writeDelayAnalysis(a, dir, trial);
    std::printf("%s", makeDelaySummary(a, trial).c_str());
    if (!a.points.empty() && a.points.back().cutoffHz + o.stepHz <= o.lastHz)
        std::printf("  (cut-offs above %.0f Hz, a quarter of the frame rate, were skipped)\n", a.points.back().cutoffHz);
    std::printf("wrote %s/delay_analysis.csv, delay_analysis_per_dof.csv, .svg and .txt\n", dir.c_str());
    return 0;
}

}  // namespace rtmsk::cli
