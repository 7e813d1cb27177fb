// rtmsk analyze delay: which real-time cut-off to choose, measured on the
// lab's own trial (tools/delay_analysis.hpp).
#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli.hpp"
#include "common/error.hpp"
#include "common/text.hpp"
#include "tools/delay_analysis.hpp"
#include "tools/joint_reaction_tool.hpp"

namespace rtmsk::cli {

namespace {

// rtmsk analyze --setup: every analysis of an AnalyzeTool setup that is on,
// in the AnalysisSet's order: those rtmsk implements run, each other one is
// named and skipped (never silently).
int runAnalyzeSetup(const Flags& flags) {
    const std::string path = flags.get("setup");
    const bool quiet = flags.has("quiet");
    const AnalyzeToolSetup tool = readAnalyzeToolSetup(path);
    int status = 0, ran = 0;
    bool jointReactionDone = false, staticOptimizationDone = false;
    for (const AnalysisEntry& a : tool.analyses) {
        if (!a.on) continue;
        if (a.type == "JointReaction" && !jointReactionDone) {
            jointReactionDone = true, ++ran;
            JointReactionSetup setup = readJointReactionSetup(path);
            applyAnalyzeOverrides(flags, setup);
            if (flags.has("forces")) setup.forcesFile = flags.get("forces");
            if (flags.has("states")) setup.statesFile = flags.get("states"), setup.coordinatesFile.clear();
            ProgressBar bar("joint reactions");
            JointReactionToolOptions options;
            if (!quiet) options.progress = [&](int d, int t) { bar.update(d, t); };
            if (flags.has("knee-contact")) options.kneeContact = flags.getList("knee-contact");
            if (flags.has("intercondylar-distance")) options.intercondylarDistance = getNumber(flags, "intercondylar-distance");
            if (!(options.intercondylarDistance >= 0.005 && options.intercondylarDistance <= 0.2))
                throw Error("--intercondylar-distance must lie between 0.005 and 0.2 m (the condyles' centres, e.g. 0.04)");
            const JointReactionToolRun run = runJointReactionTool(setup, options);
            if (!quiet) bar.finish();
            printWarnings(run.warnings, quiet);
            if (!quiet)
                for (const std::string& n : run.notes) std::fprintf(stderr, "%s\n", n.c_str());
            const std::vector<std::string> written = writeJointReactionOutputs(run, setup);
            const Eigen::Index frames = run.result.time.size();
            std::printf("joint reactions (%s '%s'): %zu reaction(s), %ld frames (%.3f to %.3f s), accelerations from forward dynamics\n",
                        a.type.c_str(), a.name.c_str(), run.result.labels.size() / 9, static_cast<long>(frames), run.result.time[0],
                        run.result.time[frames - 1]);
            for (const std::string& w : written) std::printf("wrote %s\n", w.c_str());
        } else if (a.type == "StaticOptimization" && !staticOptimizationDone) {
            staticOptimizationDone = true, ++ran;
            StaticOptimizationSetup setup = readStaticOptimizationSetup(path);
            applyAnalyzeOverrides(flags, setup);
            status = std::max(status, runStaticOptimizationSetup(setup, quiet));
        } else {
            const bool repeated = a.type == "JointReaction" || a.type == "StaticOptimization";
            std::fprintf(stderr, "note: %s:%d: %s '%s' is skipped: %s\n", path.c_str(), a.line, a.type.c_str(), a.name.c_str(),
                         repeated ? "rtmsk runs the first of each kind" : "rtmsk does not implement it (it runs JointReaction and StaticOptimization)");
        }
    }
    if (ran == 0) throw Error(path + ": no analysis that rtmsk implements (JointReaction, StaticOptimization) is on in its AnalysisSet");
    return status;
}

}  // namespace

int runAnalyze(const Flags& flags) {
    if (flags.operands.empty()) {
        if (!flags.has("setup")) throw Error("give an OpenSim AnalyzeTool setup (--setup <setup.xml>), or an analysis: rtmsk analyze delay ...");
        return runAnalyzeSetup(flags);
    }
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
