#pragma once
// OpenSense's setup files, paths resolved against the setup's folder as
// OpenSim resolves them: the IMUPlacer (calibration) and the
// IMUInverseKinematicsTool (orientation tracking).
#include <Eigen/Core>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace rtmsk {

// sensor_to_opensim_rotations: space-fixed X, Y, Z angles (rad) taking the
// sensors' world frame to OpenSim's (Y up).
struct ImuPlacerSetup {
    std::string setupFile, modelFile, orientationsFile, outputModelFile;
    std::string baseImuLabel, baseHeadingAxis;  // both empty: no heading correction
    Eigen::Vector3d sensorToOpenSim = Eigen::Vector3d::Zero();
};

ImuPlacerSetup readImuPlacerSetup(const std::string& path);

struct ImuIkSetup {
    std::string setupFile, modelFile, orientationsFile, resultsDirectory, outputMotionFile;
    std::optional<std::pair<double, double>> timeRange;
    double accuracy = 1e-5;
    bool reportErrors = true;
    Eigen::Vector3d sensorToOpenSim = Eigen::Vector3d::Zero();
    std::vector<std::pair<std::string, double>> weights;  // OrientationWeightSet; absent sensors weigh 1
};

ImuIkSetup readImuIkSetup(const std::string& path);

// True when the file's tool element is an IMUInverseKinematicsTool (so
// `rtmsk ik --setup` can dispatch on it).
bool isImuIkSetup(const std::string& path);

}  // namespace rtmsk
