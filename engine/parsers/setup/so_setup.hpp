#pragma once
// OpenSim's AnalyzeTool setup with a StaticOptimization analysis, and the
// force set files it names (reserve actuators). Paths are resolved as
// OpenSim resolves them: against the setup's folder.
#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

namespace rtmsk {

// OpenSim's reserve actuators: CoordinateActuator (a generalized force on a
// coordinate), PointActuator (a force at a point of a body) and
// TorqueActuator (a torque on body A, its opposite on body B).
struct ActuatorSpec {
    enum class Kind { Coordinate, Point, Torque };
    Kind kind = Kind::Coordinate;
    std::string name;
    std::string coordinate;                         // Coordinate
    std::string body;                               // Point
    Eigen::Vector3d point = Eigen::Vector3d::Zero();
    bool pointIsGlobal = false;
    Eigen::Vector3d direction = Eigen::Vector3d::UnitX();
    bool forceIsGlobal = false;
    std::string bodyA, bodyB;                       // Torque
    Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
    bool torqueIsGlobal = true;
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
    // optimizer_convergence_criterion and _max_iterations are IPOPT's: ours solves to rounding, in its own bounded steps.
};

StaticOptimizationSetup readStaticOptimizationSetup(const std::string& path);

// The reserve actuators of a force set file (or of a model's ForceSet).
// Other actuator types (a PathActuator) are refused by name.
std::vector<ActuatorSpec> readActuators(const std::string& path);

}  // namespace rtmsk
