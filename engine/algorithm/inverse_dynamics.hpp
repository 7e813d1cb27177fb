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

#include "multibody/loads.hpp"
#include "multibody/kinematics.hpp"
#include "multibody/model.hpp"

namespace rtmsk {

// Force and moment that a joint's parent applies to its child, the moment
// about the joint centre (the origin of the joint's child-side frame M).
struct JointLoad {
    Eigen::Vector3d forceInGround = Eigen::Vector3d::Zero(), momentInGround = Eigen::Vector3d::Zero();
    Eigen::Vector3d forceInChild = Eigen::Vector3d::Zero(), momentInChild = Eigen::Vector3d::Zero();  // child body frame
    Eigen::Vector3d forceInParent = Eigen::Vector3d::Zero(), momentInParent = Eigen::Vector3d::Zero();  // parent body frame
    Eigen::Vector3d centerInGround = Eigen::Vector3d::Zero();
};

// The per-worker workspace (Pinocchio's Data half): everything one
// calcInverseDynamics writes, sized once for one model.
class InverseDynamicsData {
public:
    explicit InverseDynamicsData(const Model& model);
    // tau of the last calcInverseDynamics, model coordinate order (N m rotational, N otherwise).
    const Eigen::VectorXd& getTau() const { return tau_; }
    // Joint loads of the last calcInverseDynamics, one per joint (file order).
    const std::vector<JointLoad>& getJointLoads() const { return jointLoads_; }
    // The poses and coordinate screws of the last call's q (calcPositionKinematics with derivatives).
    const KinematicsData& getKinematics() const { return kin_; }
    // For calcInverseDynamicsOnPoses: the caller forms them here first.
    KinematicsData& updKinematics() { return kin_; }

private:
    friend const Eigen::VectorXd& calcInverseDynamics(const Model&, InverseDynamicsData&, const Eigen::VectorXd&, const Eigen::VectorXd&,
                                                      const Eigen::VectorXd&, const std::vector<AppliedLoad>&);
    friend const Eigen::VectorXd& calcInverseDynamicsOnPoses(const Model&, InverseDynamicsData&, const Eigen::VectorXd&, const Eigen::VectorXd&,
                                                             const Eigen::VectorXd&, const std::vector<AppliedLoad>&);
    KinematicsData kin_;
    // Per body, in ground: angular velocity and acceleration, velocity and
    // acceleration of the body origin, applied force and moment about the ground
    // origin, and the load its child joints draw from it.
    std::vector<Eigen::Vector3d> w_, dw_, v_, a_, appliedF_, appliedM_, childF_, childM_;
    std::vector<JointLoad> jointLoads_;
    Eigen::VectorXd tau_;
};

// tau = M(q) q'' + C(q, q') + G(q) - J^T f_ext, into data (returned). Checks
// that the vectors, the loads' bodies and data fit the model, and throws
// rtmsk::Error saying which does not; allocates nothing otherwise.
const Eigen::VectorXd& calcInverseDynamics(const Model& model, InverseDynamicsData& data, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                           const Eigen::VectorXd& qdd, const std::vector<AppliedLoad>& loads);
// The same on the poses already in data.updKinematics() for this q
// (calcPositionKinematics with derivatives): a caller that needs the poses
// first (joint reactions: the muscles' path loads) forms them once.
const Eigen::VectorXd& calcInverseDynamicsOnPoses(const Model& model, InverseDynamicsData& data, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                                  const Eigen::VectorXd& qdd, const std::vector<AppliedLoad>& loads);

// A body's spatial inertia about the ground origin, in ground: (angular,
// linear) rows acting on a twist (angular velocity, velocity of the body
// point at the ground origin).
using SpatialInertia = Eigen::Matrix<double, 6, 6>;

// What calcMassMatrix leaves behind, sized once: each body's subtree
// inertia, and each coordinate's screw (per unit rate: angular velocity, and
// the velocity of the moved body's point at the ground origin).
struct MassMatrixData {
    std::vector<SpatialInertia> composite;
    Eigen::Matrix<double, 6, Eigen::Dynamic> screws;
};

// M(q), the joint-space mass matrix (model coordinates), by the
// composite-rigid-body algorithm over the coordinates' screws in ground:
// each body's spatial inertia summed over its subtree, then
// M_ij = s_i^T I_subtree s_j for every pair of coordinates moving one body.
// kin: calcPositionKinematics with derivatives. Sizes `data` and M on the
// first call; allocates nothing after. test_joint_reactions checks
// M q'' = ID(q, 0, q'') - ID(q, 0, 0).
void calcMassMatrix(const Model& model, const KinematicsData& kin, MassMatrixData& data, Eigen::MatrixXd& M);

// OpenSim's output labels: coordinate + "_moment" (rotational) or "_force".
std::vector<std::string> getGeneralizedForceLabels(const Model& model);


}  // namespace rtmsk
