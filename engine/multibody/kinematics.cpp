#include "multibody/kinematics.hpp"

namespace rtmsk {

KinematicsData::KinematicsData(const Model& model)
    : X_GB(model.bodies.size()),
      axis(3, model.getNumCoordinates()),
      origin(3, model.getNumCoordinates()),
      linear(3, model.getNumCoordinates()) {}

namespace {

inline FunctionValue evalAxis(const TransformAxis& a, const Eigen::VectorXd& q) {
    return a.function.calc(a.coordinate >= 0 ? q[a.coordinate] : 0.0);
}

// X_FM = Rot(f0,a0) Rot(f1,a1) Rot(f2,a2), translated by sum f_i a_i in F.
// With derivatives, accumulates per-coordinate angular and linear rates in F.
template <bool kDerivatives>
Transform jointTransform(const Joint& joint, const Eigen::VectorXd& q, KinematicsData* data) {
    Transform X;
    for (const TransformAxis& a : joint.axes) {
        const FunctionValue fv = evalAxis(a, q);
        if (a.isRotation) {
            if constexpr (kDerivatives)
                if (a.coordinate >= 0) data->axis.col(a.coordinate) += fv.df * (X.R * a.axis);
            if (fv.f != 0.0) X.R = X.R * Eigen::AngleAxisd(fv.f, a.axis).toRotationMatrix();
        } else {
            X.p += fv.f * a.axis;
            if constexpr (kDerivatives)
                if (a.coordinate >= 0) data->linear.col(a.coordinate) += fv.df * a.axis;
        }
    }
    return X;
}

}  // namespace

void calcPositionKinematics(const Model& model, KinematicsData& data, const Eigen::VectorXd& q, bool withDerivatives) {
    data.X_GB[0] = Transform{};
    if (withDerivatives) {
        data.axis.setZero();
        data.linear.setZero();
    }
    for (int j : model.jointOrder) {
        const Joint& joint = model.joints[j];
        const Transform X_GF = data.X_GB[joint.parentBody] * joint.X_PF;
        Transform X_FM;
        if (withDerivatives) {
            X_FM = jointTransform<true>(joint, q, &data);
            // Rates were accumulated in F; the rotation acts about M's origin.
            const Transform X_GM = X_GF * X_FM;
            for (int c : joint.coordinates) {
                data.axis.col(c) = X_GF.R * data.axis.col(c);
                data.linear.col(c) = X_GF.R * data.linear.col(c);
                data.origin.col(c) = X_GM.p;
            }
            data.X_GB[joint.childBody] = X_GM * joint.X_BM.inverse();
        } else {
            X_FM = jointTransform<false>(joint, q, nullptr);
            data.X_GB[joint.childBody] = X_GF * X_FM * joint.X_BM.inverse();
        }
    }
}

}  // namespace rtmsk
