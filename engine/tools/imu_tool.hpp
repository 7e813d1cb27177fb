#pragma once
// OpenSense's workflow, offline: the IMU placer (calibration) and IMU
// inverse kinematics. Conventions, stated once:
//   - an orientation table's quaternion q = (w, x, y, z) is the sensor frame
//     S in the sensors' world frame W (R_WS, Hamilton, active, as SimTK's
//     Quaternion and Eigen's); OpenSim reads it so.
//   - sensor_to_opensim_rotations (a, b, c) are space-fixed X, Y, Z angles:
//     R_GW = Rz(c) Ry(b) Rx(a), applied to every sample: R_GS = R_GW R_WS.
//   - heading correction turns about ground Y so that the base IMU's heading
//     axis points along the model's base body X in its default pose.
#include <string>
#include <vector>

#include "algorithm/ik/ik.hpp"
#include "io/table_io.hpp"
#include "multibody/model.hpp"
#include "parsers/setup/imu_setup.hpp"
#include "tools/tool_support.hpp"
#include "trial/imu_placement.hpp"

namespace rtmsk {

// Orientations in ground, per row and sensor (NaN where missing), after the
// sensor-to-OpenSim rotation.
struct GroundOrientations {
    std::vector<std::string> sensors;
    Eigen::VectorXd time;
    std::vector<Eigen::Matrix3d> R_GS;  // row-major: rows x sensors
    const Eigen::Matrix3d& at(Eigen::Index row, std::size_t sensor) const {
        return R_GS[static_cast<std::size_t>(row) * sensors.size() + sensor];
    }
};
GroundOrientations toGroundOrientations(const QuaternionTable& table, const Eigen::Matrix3d& R_GW);

// The IMUPlacer: every column "<frame>_imu" whose frame is a body of the
// model is placed at that body's mass centre (or keeps the translation of
// the model's IMU of that name), rotated so that in the model's default pose
// it reads the first row's orientation.
ImuPlacerResult runImuPlacer(const Model& model, const ImuPlacerSetup& setup);

struct ImuIkResult {
    std::vector<std::string> sensors;  // per orientation task (the model's IMUs with a column), in body order
    Eigen::VectorXd time;
    Eigen::MatrixXd q;                 // frames x coordinates (model units)
    Eigen::MatrixXd orientationError;  // frames x sensors (rad, NaN where missing)
    Eigen::VectorXd objective;         // per frame: 1/2 sum w theta^2 / sum w
    Eigen::VectorXi iterations;
    int unconverged = 0;
    double solveSeconds = 0;
};

// OpenSense's IMUInverseKinematicsTool: every model IMU with a column of its
// name is tracked (weights from the setup, else 1), frames within the time
// range, couplers exact, each frame warm-started from the last.
ImuIkResult runImuIk(const Model& model, const ImuIkSetup& setup, std::vector<std::string>* warnings = nullptr);

// OpenSim's _orientationErrors.sto.
Table makeOrientationErrorsTable(const ImuIkResult& result);

// rtmsk imu place: OpenSense's IMUPlacer (tools/tool_support.hpp's contract).
struct ImuPlaceToolRun {
    Model model;
    ImuPlacerResult placed;
    std::vector<std::string> warnings, inputs;
};
ImuPlaceToolRun runImuPlaceTool(const ImuPlacerSetup& setup);
// The calibrated model: the setup's output_model_file, else
// calibrated_<model's file name> in the current folder (OpenSense's name).
std::string getCalibratedModelFile(const ImuPlacerSetup& setup);
std::vector<std::string> writeImuPlaceOutputs(const ImuPlaceToolRun& run, const ImuPlacerSetup& setup);

// rtmsk ik with an IMUInverseKinematicsTool setup.
struct ImuIkToolRun {
    Model model;
    ImuIkResult result;
    std::vector<std::string> warnings, inputs;
};
ImuIkToolRun runImuIkTool(const ImuIkSetup& setup);
// The motion (the setup's output_motion_file, else ik_<orientations>.mot) in
// the results directory, and <motion stem>_orientationErrors.sto as asked.
std::vector<std::string> writeImuIkOutputs(const ImuIkToolRun& run, const ImuIkSetup& setup);

}  // namespace rtmsk
