#pragma once
// Inverse dynamics by a recursive Newton-Euler pass on our own kinematics:
// tau = M(q) q'' + C(q, q') + G(q) - J^T f_ext for every coordinate, and on the
// way the 3D net joint loads (what each parent applies to its child through
// the joint). Joint velocities and accelerations come straight from each
// joint's spatial transform and its functions' first and second derivatives,
// so spline-driven CustomJoints (the knee) are exact. Allocates nothing per
// frame. Checked against Simbody's residual forces (SimbodyInverseDynamics).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "external_loads.hpp"
#include "kinematics.hpp"
#include "model.hpp"

namespace rtmsk {

// Force and moment that a joint's parent applies to its child, the moment
// about the joint centre (the origin of the joint's child-side frame M).
struct JointLoad {
    Eigen::Vector3d forceInGround = Eigen::Vector3d::Zero(), momentInGround = Eigen::Vector3d::Zero();
    Eigen::Vector3d forceInChild = Eigen::Vector3d::Zero(), momentInChild = Eigen::Vector3d::Zero();  // child body frame
    Eigen::Vector3d centerInGround = Eigen::Vector3d::Zero();
};

class InverseDynamicsSolver {
public:
    explicit InverseDynamicsSolver(const Model& model);

    // tau in model coordinate order (N m for rotational, N otherwise).
    void calcGeneralizedForces(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, const Eigen::VectorXd& qddot,
                               const std::vector<AppliedLoad>& loads, Eigen::VectorXd& tau);
    // Joint loads of the last calcGeneralizedForces, one per joint (file order).
    const std::vector<JointLoad>& getJointLoads() const { return jointLoads_; }

    // OpenSim's output labels: coordinate + "_moment" (rotational) or "_force".
    std::vector<std::string> getLabels() const;
    const Model& getModel() const { return model_; }

private:
    const Model& model_;
    KinematicsData kin_;
    // Per body, in ground: angular velocity and acceleration, velocity and
    // acceleration of the body origin, applied force and moment about the ground
    // origin, and the load its child joints draw from it.
    std::vector<Eigen::Vector3d> w_, dw_, v_, a_, appliedF_, appliedM_, childF_, childM_;
    std::vector<JointLoad> jointLoads_;
};

}  // namespace rtmsk
