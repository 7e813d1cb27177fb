#pragma once
// OpenSim's AnalyzeTool setup with a StaticOptimization analysis, and the
// force set files it names (reserve actuators). Paths are resolved as
// OpenSim resolves them: against the setup's folder.
#include <limits>
#include <string>
#include <vector>

namespace rtmsk {

struct CoordinateActuatorSpec {
    std::string name, coordinate;
    double optimalForce = 1;
    double minControl = -std::numeric_limits<double>::infinity();
    double maxControl = std::numeric_limits<double>::infinity();
};

struct StaticOptimizationSetup {
    std::string setupFile, toolName, modelFile;
    std::vector<std::string> forceSetFiles;
    bool replaceForceSet = false;
    std::string resultsDirectory, coordinatesFile, externalLoadsFile;
    double cutoffHz = -1;  // the coordinates' low-pass (AnalyzeTool's lowpass_cutoff_frequency_for_coordinates)
    double initialTime = -std::numeric_limits<double>::infinity(), finalTime = std::numeric_limits<double>::infinity();
    // The StaticOptimization analysis.
    double startTime = -std::numeric_limits<double>::infinity(), endTime = std::numeric_limits<double>::infinity();
    int stepInterval = 1;
    double activationExponent = 2;
    bool useMusclePhysiology = true;
    bool useModelForceSet = true;
    double convergenceCriterion = 1e-4;  // OpenSim's optimiser setting, reported (ours solves to rounding)
    int maxIterations = 100;
};

StaticOptimizationSetup readStaticOptimizationSetup(const std::string& path);

// The CoordinateActuators of a force set file (or of a model's ForceSet).
// Actuator types static optimisation cannot use yet are refused by name.
std::vector<CoordinateActuatorSpec> readCoordinateActuators(const std::string& path);

}  // namespace rtmsk
