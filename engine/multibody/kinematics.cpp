#include "multibody/kinematics.hpp"

#include <cmath>

#include "common/check.hpp"

namespace rtmsk {

KinematicsData::KinematicsData(const Model& model)
    : X_GB(model.bodies.size()),
      axis(3, model.getNumCoordinates()),
      origin(3, model.getNumCoordinates()),
      linear(3, model.getNumCoordinates()) {
    // Set for the coordinates of joints a pass over some joints skips: their screws then read zero, not garbage.
    axis.setZero();
    origin.setZero();
    linear.setZero();
    for (const Joint& joint : model.joints) {
        axisStart.push_back(static_cast<int>(axisRate.size()));
        axisRate.resize(axisRate.size() + joint.axes.size());
    }
}

namespace {

inline FunctionValue evalAxis(const TransformAxis& a, const Eigen::VectorXd& q) {
    return a.function.calc(a.coordinate >= 0 ? q[a.coordinate] : 0.0);
}

// Rot(axis, angle) for a unit axis, from s = sin(angle) and c = cos(angle):
// c I + (1 - c) axis axis^T + s [axis]x, as Eigen's AngleAxis forms it (to the
// bit), but with one sincos instead of separate sin and cos calls.
inline Eigen::Matrix3d calcRotation(const Eigen::Vector3d& axis, double s, double c) {
    const Eigen::Vector3d sinAxis = s * axis, cos1Axis = (1 - c) * axis;
    Eigen::Matrix3d R;
    R(0, 1) = cos1Axis.x() * axis.y() - sinAxis.z();
    R(1, 0) = cos1Axis.x() * axis.y() + sinAxis.z();
    R(0, 2) = cos1Axis.x() * axis.z() + sinAxis.y();
    R(2, 0) = cos1Axis.x() * axis.z() - sinAxis.y();
    R(1, 2) = cos1Axis.y() * axis.z() - sinAxis.x();
    R(2, 1) = cos1Axis.y() * axis.z() + sinAxis.x();
    R.diagonal() = cos1Axis.cwiseProduct(axis).array() + c;
    return R;
}

// R := R Rot(axis, angle), without forming Rot: with u = R axis, Rodrigues'
// formula turns each column into c R_j + (1 - c) axis_j u + s (u x R_j).
// Half the work of building the rotation and multiplying by it, which in IK
// (a few hundred joint transforms per frame) is worth having.
inline void rotateBy(Eigen::Matrix3d& R, const Eigen::Vector3d& axis, const Eigen::Vector3d& u, double s, double c) {  // s, c: of the angle
    for (int j = 0; j < 3; ++j) {
        const Eigen::Vector3d column = R.col(j);
        R.col(j) = c * column + ((1 - c) * axis[j]) * u + s * u.cross(column);
    }
}

// X_FM = Rot(f0,a0) Rot(f1,a1) Rot(f2,a2), translated by sum f_i a_i in F.
// With derivatives, accumulates per-coordinate angular and linear rates in F.
// Axes whose angle is zero (a joint's unused rotations) cost nothing.
// With derivatives, also each axis's rate (where rates is given), its direction still in F.
template <bool kDerivatives>
Transform jointTransform(const Joint& joint, const Eigen::VectorXd& q, KinematicsData::AxisRate* rates, KinematicsData* data) {
    Transform X;
    bool rotated = false;
    for (std::size_t i = 0; i < joint.axes.size(); ++i) {
        const TransformAxis& a = joint.axes[i];
        const FunctionValue fv = evalAxis(a, q);
        if (a.coordinate < 0 && fv.f == 0.0) continue;  // a constant zero: no motion, no rate
        if (a.isRotation) {
            if (!rotated) {
                if constexpr (kDerivatives)
                    if (a.coordinate >= 0) {
                        data->axis.col(a.coordinate) += fv.df * a.axis;
                        if (rates) rates[i] = {a.axis, fv.df, fv.ddf};
                    }
                if (fv.f != 0.0) {
                    X.R = calcRotation(a.axis, std::sin(fv.f), std::cos(fv.f));
                    rotated = true;
                }
            } else {
                const Eigen::Vector3d u = X.R * a.axis;
                if constexpr (kDerivatives)
                    if (a.coordinate >= 0) {
                        data->axis.col(a.coordinate) += fv.df * u;
                        if (rates) rates[i] = {u, fv.df, fv.ddf};
                    }
                if (fv.f != 0.0) rotateBy(X.R, a.axis, u, std::sin(fv.f), std::cos(fv.f));
            }
        } else {
            X.p += fv.f * a.axis;
            if constexpr (kDerivatives)
                if (a.coordinate >= 0) {
                    data->linear.col(a.coordinate) += fv.df * a.axis;
                    if (rates) rates[i] = {a.axis, fv.df, fv.ddf};
                }
        }
    }
    return X;
}

// X_GB = X_GM X_BM^-1, without forming the inverse.
inline Transform calcBodyPose(const Transform& X_GM, const Transform& X_BM) {
    const Eigen::Matrix3d R = X_GM.R * X_BM.R.transpose();
    return {R, X_GM.p - R * X_BM.p};
}

}  // namespace

void calcPositionKinematics(const Model& model, KinematicsData& data, const Eigen::VectorXd& q, bool withDerivatives) {
    calcPositionKinematics(model, data, q, withDerivatives, model.jointOrder);
}

void calcPositionKinematics(const Model& model, KinematicsData& data, const Eigen::VectorXd& q, bool withDerivatives,
                            const std::vector<int>& joints) {
    checkSize("calcPositionKinematics", "q", q.size(), model.getNumCoordinates());
    checkSize("calcPositionKinematics", "the workspace's bodies", data.X_GB.size(), model.bodies.size());
    checkSize("calcPositionKinematics", "the workspace's coordinates", data.axis.cols(), model.getNumCoordinates());
    data.X_GB[0] = Transform{};
    if (withDerivatives) {
        data.axis.setZero();
        data.linear.setZero();
    }
    for (int j : joints) {
        const Joint& joint = model.joints[j];
        const Transform X_GF = data.X_GB[joint.parentBody] * joint.X_PF;
        Transform X_FM;
        if (withDerivatives) {
            KinematicsData::AxisRate* rates =
                data.recordAxisRates ? data.axisRate.data() + data.axisStart[static_cast<std::size_t>(j)] : nullptr;
            X_FM = jointTransform<true>(joint, q, rates, &data);
            // Rates were accumulated in F; the rotation acts about M's origin.
            const Transform X_GM = X_GF * X_FM;
            for (int c : joint.coordinates) {
                data.axis.col(c) = X_GF.R * data.axis.col(c);
                data.linear.col(c) = X_GF.R * data.linear.col(c);
                data.origin.col(c) = X_GM.p;
            }
            if (rates)
                for (std::size_t i = 0; i < joint.axes.size(); ++i)
                    if (joint.axes[i].coordinate >= 0) rates[i].direction = X_GF.R * rates[i].direction;
            data.X_GB[joint.childBody] = calcBodyPose(X_GM, joint.X_BM);
        } else {
            X_FM = jointTransform<false>(joint, q, nullptr, nullptr);
            data.X_GB[joint.childBody] = calcBodyPose(X_GF * X_FM, joint.X_BM);
        }
    }
}

}  // namespace rtmsk
