#pragma once
// OpenSim's AnalyzeTool setup with a StaticOptimization analysis, and the
// force set files it names (reserve actuators). Paths are resolved as
// OpenSim resolves them: against the setup's folder.
#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "multibody/actuator.hpp"

namespace rtmsk {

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
    // The AnalysisSet's other analyses that are on ("MuscleAnalysis 'MuscleAnalysis'"): not static optimisation's business.
    std::vector<std::string> otherAnalyses;
    // optimizer_convergence_criterion and _max_iterations are IPOPT's: ours solves to rounding, in its own bounded steps.
};

StaticOptimizationSetup readStaticOptimizationSetup(const std::string& path);

// The actuators of a force set file (or of a model's ForceSet) that act on
// the skeleton directly (multibody/actuator.hpp), as the file names them:
// not bound to a model yet. Other actuator types (a PathActuator) are
// refused by name.
std::vector<Actuator> readActuators(const std::string& path);
// The names of a model's (or force set file's) ForceSet members, in the file's order.
std::vector<std::string> readForceSetNames(const std::string& path);

}  // namespace rtmsk
