#pragma once
// OpenSim's AnalyzeTool setups: the tool's inputs (model, force sets,
// coordinates or states, external loads, times), the analyses its
// AnalysisSet lists, and what rtmsk runs of them (StaticOptimization,
// JointReaction); and the force set files they name (reserve actuators).
// Paths are resolved as OpenSim resolves them: against the setup's folder,
// either system's separators.
#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "multibody/actuator.hpp"

namespace rtmsk {

// One entry of the AnalysisSet: its element ("JointReaction"), its name, whether it is on.
struct AnalysisEntry {
    std::string type, name;
    bool on = true;
    int line = 0;
};

// What every analysis of one AnalyzeTool setup shares.
struct AnalyzeToolSetup {
    std::string setupFile, toolName, modelFile;
    std::vector<std::string> forceSetFiles;
    bool replaceForceSet = false;
    std::string resultsDirectory;
    // The motion: a coordinates file (low-passed at cutoffHz, speeds and
    // accelerations from splines, as the AnalyzeTool does), or a states file
    // (each row's q and u as they are, columns <coordinate> and <coordinate>_u).
    std::string coordinatesFile, statesFile, speedsFile, externalLoadsFile;
    double cutoffHz = -1;  // lowpass_cutoff_frequency_for_coordinates
    double initialTime = -std::numeric_limits<double>::infinity(), finalTime = std::numeric_limits<double>::infinity();
    std::vector<AnalysisEntry> analyses;
    // The analysis the setup is read for: its own times and step (OpenSim's Analysis base).
    double startTime = -std::numeric_limits<double>::infinity(), endTime = std::numeric_limits<double>::infinity();
    int stepInterval = 1;
};
AnalyzeToolSetup readAnalyzeToolSetup(const std::string& path);

struct StaticOptimizationSetup : AnalyzeToolSetup {
    double activationExponent = 2;
    bool useMusclePhysiology = true;
    bool useModelForceSet = true;
    // The AnalysisSet's other analyses that are on ("MuscleAnalysis 'MuscleAnalysis'"): not static optimisation's business.
    std::vector<std::string> otherAnalyses;
    // optimizer_convergence_criterion and _max_iterations are IPOPT's: ours solves to rounding, in its own bounded steps.
};
StaticOptimizationSetup readStaticOptimizationSetup(const std::string& path);

// OpenSim's JointReaction analysis. Lists of one entry apply to every joint.
struct JointReactionSetup : AnalyzeToolSetup {
    std::string analysisName = "JointReaction";  // the output is <tool>_<analysisName>_ReactionLoads.sto
    std::string forcesFile;                      // every actuator's force by name (static optimisation's _force.sto); empty: from the states
    std::vector<std::string> jointNames{"ALL"}, onBodies{"child"}, inFrames{"ground"};
};
JointReactionSetup readJointReactionSetup(const std::string& path);

// The actuators of a force set file (or of a model's ForceSet) that act on
// the skeleton directly (multibody/actuator.hpp), as the file names them:
// not bound to a model yet. Other actuator types (a PathActuator) are
// refused by name.
std::vector<Actuator> readActuators(const std::string& path);
// The names of a model's (or force set file's) ForceSet members, in the file's order.
std::vector<std::string> readForceSetNames(const std::string& path);

}  // namespace rtmsk
