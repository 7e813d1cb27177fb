#pragma once
// OpenSense's IMU placement maths, shared by `rtmsk imu place` and the
// pipeline's live calibration (imu.calibrate_frames). Conventions as in
// tools/imu_tool.hpp: R_GS is a sensor's orientation in ground, after the
// sensor-to-OpenSim rotation; heading correction turns about ground Y.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "multibody/model.hpp"

namespace rtmsk {

// sensor_to_opensim_rotations (a, b, c), space-fixed X, Y, Z angles: R_GW = Rz(c) Ry(b) Rx(a).
Eigen::Matrix3d makeSensorToOpenSim(const Eigen::Vector3d& spaceFixedXYZ);

// OpenSense's heading correction (rad, about ground Y) from the base IMU's
// orientation in ground; `axis` is x, y or z, optionally with a sign.
double calcHeadingCorrection(const Model& model, const Eigen::Matrix3d& baseImu, const std::string& axis);

struct ImuPlacerResult {
    std::vector<Imu> imus;     // placed: body, X_BS (the body's mass centre, R_GB^T R_GS)
    double headingCorrection = 0;  // rad
    std::vector<std::string> unmatched;  // columns naming no <body>_imu
};

// The average orientation of a static phase: the unit quaternion q
// maximising sum (q . q_i)^2, the principal eigenvector of sum q_i q_i^T
// (so q and -q count alike). spread: the largest angle of any sample from it.
Eigen::Quaterniond calcQuaternionMean(const std::vector<Eigen::Quaterniond>& samples, double* spread = nullptr);

// The placement itself, from one orientation per sensor in ground (R_GS,
// after the sensor-to-OpenSim rotation): heading correction when baseImu
// and headingAxis are given, then each "<body>_imu" placed as below.
ImuPlacerResult placeImus(const Model& model, const std::vector<std::string>& sensors, std::vector<Eigen::Matrix3d> R_GS,
                          const std::string& baseImu, const std::string& headingAxis);

// The model file with the placed IMUs added (OsimDocument::addImus), written
// to outputFile: both OpenSim and rtmsk load it. 4.x files only.
void writeCalibratedModel(const std::string& modelFile, const std::vector<Imu>& imus, const Model& model, const std::string& outputFile);

}  // namespace rtmsk
