#include "trial/imu_placement.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

#include "common/error.hpp"
#include "io/table_io.hpp"
#include "multibody/kinematics.hpp"
#include "parsers/osim/osim_document.hpp"

namespace rtmsk {

Eigen::Matrix3d makeSensorToOpenSim(const Eigen::Vector3d& a) {
    return (Eigen::AngleAxisd(a.z(), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(a.y(), Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(a.x(), Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
}

namespace {

// The model's base body: the child of the first joint whose parent is ground.
int findBaseBody(const Model& model) {
    for (const auto& j : model.joints)
        if (j.parentBody == 0) return j.childBody;
    throw Error(model.sourceFile + ": no joint has ground as its parent, so there is no base body for heading correction");
}

KinematicsData calcDefaultPose(const Model& model) {
    KinematicsData k(model);
    Eigen::VectorXd q = model.getDefaultQ();
    model.applyCouplers(q);
    calcPositionKinematics(model, k, q, false);
    return k;
}

}  // namespace

double calcHeadingCorrection(const Model& model, const Eigen::Matrix3d& R, const std::string& axisName) {
    std::string axis = axisName;
    const double sign = axis.front() == '-' ? -1.0 : 1.0;
    if (axis.front() == '-' || axis.front() == '+') axis.erase(0, 1);
    const int column = (axis == "x" || axis == "X") ? 0 : (axis == "y" || axis == "Y") ? 1 : 2;
    const Eigen::Vector3d heading = sign * R.col(column);
    const Eigen::Vector3d baseX = calcDefaultPose(model).X_GB[static_cast<std::size_t>(findBaseBody(model))].R.col(0);
    double angle = std::acos(std::clamp(heading.dot(baseX), -1.0, 1.0));
    if (baseX.cross(heading).y() > 0) angle = -angle;
    return angle;
}

Eigen::Quaterniond calcQuaternionMean(const std::vector<Eigen::Quaterniond>& samples, double* spread) {
    if (samples.empty()) throw Error("no orientation to average");
    Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
    for (const auto& q : samples) M += q.coeffs() * q.coeffs().transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(M);
    Eigen::Quaterniond mean;
    mean.coeffs() = eig.eigenvectors().col(3).normalized();  // eigenvalues ascending
    if (mean.w() < 0) mean.coeffs() = -mean.coeffs();
    if (spread) {
        *spread = 0;
        for (const auto& q : samples) *spread = std::max(*spread, 2 * std::acos(std::min(1.0, std::abs(mean.coeffs().dot(q.coeffs())))));
    }
    return mean;
}

ImuPlacerResult placeImus(const Model& model, const std::vector<std::string>& sensors, std::vector<Eigen::Matrix3d> R_GS,
                          const std::string& baseImu, const std::string& headingAxis) {
    ImuPlacerResult result;
    if (!baseImu.empty() && !headingAxis.empty()) {
        const auto base = std::find(sensors.begin(), sensors.end(), baseImu);
        if (base == sensors.end()) throw Error("no orientation for the base IMU '" + baseImu + "'");
        const Eigen::Matrix3d& R = R_GS[static_cast<std::size_t>(base - sensors.begin())];
        if (R.hasNaN()) throw Error("the base IMU '" + baseImu + "' has no orientation to calibrate from");
        result.headingCorrection = calcHeadingCorrection(model, R, headingAxis);
        const Eigen::Matrix3d turn = Eigen::AngleAxisd(result.headingCorrection, Eigen::Vector3d::UnitY()).toRotationMatrix();
        for (auto& r : R_GS) r = turn * r;
    }
    const KinematicsData pose = calcDefaultPose(model);
    for (std::size_t s = 0; s < sensors.size(); ++s) {
        const std::string& name = sensors[s];
        const auto suffix = name.rfind("_imu");
        const int body = suffix == std::string::npos ? -1 : model.findBody(name.substr(0, suffix));
        if (body <= 0) {
            result.unmatched.push_back(name);
            continue;
        }
        if (R_GS[s].hasNaN()) throw Error("IMU '" + name + "' has no orientation to calibrate from");
        Imu imu;
        imu.name = name;
        imu.body = body;
        imu.X_BS.p = model.bodies[static_cast<std::size_t>(body)].massCenter;
        for (const auto& existing : model.imus)
            if (existing.name == name && existing.body == body) imu.X_BS.p = existing.X_BS.p;
        imu.X_BS.R = pose.X_GB[static_cast<std::size_t>(body)].R.transpose() * R_GS[s];
        result.imus.push_back(imu);
    }
    if (result.imus.empty()) throw Error("no sensor names a body of " + model.sourceFile + " as <body>_imu");
    return result;
}

void writeCalibratedModel(const std::string& modelFile, const std::vector<Imu>& imus, const Model& model, const std::string& outputFile) {
    OsimDocument document(modelFile);
    document.addImus(imus, model);
    writeTextFile(outputFile, document.print());
}

}  // namespace rtmsk
