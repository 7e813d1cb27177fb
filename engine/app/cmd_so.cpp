// rtmsk so: static optimisation from OpenSim's AnalyzeTool setup.
#include <cstdio>
#include <filesystem>

#include "cli.hpp"
#include "common/error.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "tools/so_tool.hpp"

namespace rtmsk::cli {

int runSo(int argc, char** argv) {
    const Flags flags = parseFlags(argc, argv, {"setup", "model", "coordinates", "external-loads", "results-dir"}, {"quiet"});
    if (!flags.has("setup")) throw Error("give --setup <analyze_setup.xml> (an OpenSim AnalyzeTool setup with a StaticOptimization)");
    StaticOptimizationSetup setup = readStaticOptimizationSetup(flags.get("setup"));
    if (flags.has("model")) setup.modelFile = flags.get("model");
    if (flags.has("coordinates")) setup.coordinatesFile = flags.get("coordinates");
    if (flags.has("external-loads")) setup.externalLoadsFile = flags.get("external-loads");
    if (flags.has("results-dir")) setup.resultsDirectory = flags.get("results-dir");
    const bool quiet = flags.has("quiet");

    LoadReport report;
    const Model model = loadOsimModel(setup.modelFile, &report);
    if (!quiet)
        for (const auto& w : report.warnings) std::fprintf(stderr, "%s\n", w.c_str());
    std::vector<std::string> warnings;
    const StaticOptimizationRun run = runStaticOptimizationTool(model, setup, &warnings);
    for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());

    namespace fs = std::filesystem;
    fs::create_directories(setup.resultsDirectory);
    const fs::path dir(setup.resultsDirectory);
    const std::string activation = (dir / (setup.toolName + "_StaticOptimization_activation.sto")).string();
    const std::string force = (dir / (setup.toolName + "_StaticOptimization_force.sto")).string();
    writeTable(activation, makeStaticOptimizationTable(run, false));
    writeTable(force, makeStaticOptimizationTable(run, true));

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
    std::printf("wrote %s\nwrote %s\n", activation.c_str(), force.c_str());
    return unconverged > 0 ? 3 : 0;
}

}  // namespace rtmsk::cli
