// rtmsk so: static optimisation from OpenSim's AnalyzeTool setup.
#include <cstdio>
#include <filesystem>

#include "cli.hpp"
#include "common/error.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "tools/so_tool.hpp"

namespace rtmsk::cli {

int runSo(const Flags& flags) {
    if (!flags.has("setup")) throw Error("give --setup <analyze_setup.xml> (an OpenSim AnalyzeTool setup with a StaticOptimization)");
    StaticOptimizationSetup setup = readStaticOptimizationSetup(flags.get("setup"));
    applyAnalyzeOverrides(flags, setup);
    for (const std::string& other : setup.otherAnalyses)
        std::fprintf(stderr, "note: %s's %s is not run: rtmsk so runs its StaticOptimization (rtmsk analyze --setup runs the analyses rtmsk has)\n",
                     setup.setupFile.c_str(), other.c_str());
    return runStaticOptimizationSetup(setup, flags.has("quiet"));
}

void applyAnalyzeOverrides(const Flags& flags, AnalyzeToolSetup& setup) {
    if (flags.has("model")) setup.modelFile = flags.get("model");
    if (flags.has("coordinates")) setup.coordinatesFile = flags.get("coordinates"), setup.statesFile.clear();
    if (flags.has("external-loads")) setup.externalLoadsFile = flags.get("external-loads");
    if (flags.has("results-dir")) setup.resultsDirectory = flags.get("results-dir");
}

int runStaticOptimizationSetup(const StaticOptimizationSetup& setup, bool quiet) {
    const SoToolRun tool = runSoTool(setup);
    printWarnings(tool.warnings, quiet);
    const std::vector<std::string> written = writeSoOutputs(tool, setup);
    const Model& model = tool.model;
    const StaticOptimizationRun& run = tool.result;

    const int frames = static_cast<int>(run.time.size());
    int maxIterations = 0;
    double worstResidual = 0;
    for (const auto& s : run.status) maxIterations = std::max(maxIterations, s.iterations), worstResidual = std::max(worstResidual, s.residual);
    std::printf("static optimisation: %zu muscles + %zu actuators, %d frames (%.3f to %.3f s), exponent %g, muscle physiology %s\n",
                model.muscles.size(), run.actuators.size() - model.muscles.size(), frames, run.time[0], run.time[frames - 1],
                setup.activationExponent, setup.useMusclePhysiology ? "on" : "off");
    std::printf("solve: %.1f us per frame (muscle paths and optimisation), at most %d Newton steps, worst constraint residual %.2e\n",
                1e6 * run.solveSeconds / frames, maxIterations, worstResidual);
    const int unconverged = run.countUnconverged();
    if (unconverged > 0) {
        std::printf("NOT CONVERGED: %d frame(s):", unconverged);
        for (int f = 0, shown = 0; f < frames && shown < 10; ++f)
            if (!run.status[static_cast<std::size_t>(f)].converged) std::printf(" t=%.3f", run.time[f]), ++shown;
        std::printf("\n");
    }
    for (const std::string& w : written) std::printf("wrote %s\n", w.c_str());
    return unconverged > 0 ? 3 : 0;
}

}  // namespace rtmsk::cli
