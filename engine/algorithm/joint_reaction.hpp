#pragma once
// Joint reaction loads as OpenSim's JointReaction analysis computes them:
// every force of the model applied (the muscles' tensions along their
// paths, the actuators, the passive coordinate forces, the external loads,
// gravity), the accelerations those forces produce by forward dynamics
// (not the measured ones: where static optimisation leaves a residual the
// two differ, and OpenSim's record() takes the forward-dynamics ones), and
// then what each joint transmits to its child body: Simbody's mobilizer
// reaction, which includes the generalized forces applied through the joint
// (a CoordinateActuator's) but not the forces applied to bodies (a muscle's,
// a PointActuator's). Reported at the origin of the joint's frame on the
// body it acts on (child or parent), expressed in a chosen frame.
//
// Model/Data as elsewhere: JointReactionProblem is immutable and shared,
// JointReactionData is one worker's, and calcJointReactions allocates
// nothing per frame. Checked against OpenSim's own outputs (cases T and U)
// and against Simbody's calcMobilizerReactionForces on the same state and
// forces (test_joint_reactions).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "algorithm/ik/sparse_cholesky.hpp"
#include "algorithm/inverse_dynamics.hpp"
#include "multibody/actuator.hpp"
#include "multibody/loads.hpp"
#include "multibody/model.hpp"

namespace rtmsk {

// One reported reaction (an entry of OpenSim's joint_names / apply_on_bodies
// / express_in_frame lists): trial/joint_reactions.hpp binds them by name.
struct JointReactionSpec {
    int joint = -1;
    bool onChild = true;        // on the child body at M's origin, else on the parent at F's
    int frameBody = 0;          // the body the reporting frame is fixed on (0: ground)
    Transform frameInBody;      // that frame in the body (a joint's offset frame; identity: the body's own)
    std::string appliedOnName;  // OpenSim's column label parts: <joint>_on_<appliedOnName>_in_<frameName>
    std::string frameName;
};

// OpenSim's nine columns per reaction, in its order: <name>_fx ... _pz.
inline constexpr const char* kReactionColumnSuffixes[9] = {"_fx", "_fy", "_fz", "_mx", "_my", "_mz", "_px", "_py", "_pz"};

// A reaction in its spec's frame: the force and the moment (about `point`)
// the joint applies to the body, and that point (the joint frame's origin on
// the body), as OpenSim's columns _fx.._fz, _mx.._mz, _px.._pz give them.
struct ReactionLoad {
    Eigen::Vector3d force = Eigen::Vector3d::Zero(), moment = Eigen::Vector3d::Zero(), point = Eigen::Vector3d::Zero();
};

class JointReactionProblem {
public:
    // actuators: every non-muscle actuator to apply, bound to the model
    // (bindActuator), in the order their forces are given. A coordinate
    // coupler or a constraint makes forward dynamics a constrained problem,
    // which is refused by name; locked coordinates are held (no acceleration).
    JointReactionProblem(const Model& model, std::vector<Actuator> actuators, std::vector<JointReactionSpec> reactions);
    const Model& getModel() const { return *model_; }
    const std::vector<Actuator>& getActuators() const { return actuators_; }
    const std::vector<JointReactionSpec>& getReactions() const { return reactions_; }
    // Per coordinate: held by forward dynamics (locked, or moving no body: no acceleration).
    const std::vector<char>& getHeldCoordinates() const { return held_; }
    // Each reaction's name, <joint>_on_<body>_in_<frame>, as OpenSim's columns start.
    std::vector<std::string> getReactionNames() const;
    // OpenSim's column labels, 9 per reaction: <name>_{fx,fy,fz,mx,my,mz,px,py,pz}.
    std::vector<std::string> getColumnLabels() const;

private:
    const Model* model_;
    std::vector<Actuator> actuators_;
    std::vector<JointReactionSpec> reactions_;
    std::vector<char> held_;
    // The mass matrix's tree pattern (two coordinates share an entry when
    // one moves the other's body) and its elimination order, leaves first.
    std::vector<std::vector<char>> massPattern_;
    std::vector<int> eliminationOrder_;
    friend class JointReactionData;
};

// One worker's scratch, sized once for its problem.
class JointReactionData {
public:
    explicit JointReactionData(const JointReactionProblem& problem);
    const std::vector<ReactionLoad>& getReactions() const { return reactions_; }
    // The bodies' poses of the last frame (in ground).
    const std::vector<Transform>& getPoses() const { return id_.getKinematics().X_GB; }
    // The forward-dynamics accelerations of the last frame (model coordinates; 0 for held ones).
    const Eigen::VectorXd& getAccelerations() const { return qddot_; }
    // The generalized forces applied through the joints (actuators, passive forces, moving path points).
    const Eigen::VectorXd& getMobilityForces() const { return mobility_; }
    // The body loads of the last frame, summed per body (in ground, about its origin): the external ones, the muscles', the actuators'.
    const std::vector<AppliedLoad>& getBodyLoads() const { return bodyLoads_; }
    // Every joint's transmitted load of the last frame (in ground, about M's origin), one per joint.
    const std::vector<JointLoad>& getJointLoads() const { return jointLoads_; }

private:
    friend const std::vector<ReactionLoad>& calcJointReactions(const JointReactionProblem&, JointReactionData&, const Eigen::VectorXd&,
                                                               const Eigen::VectorXd&, const Eigen::VectorXd&, const Eigen::VectorXd&,
                                                               const std::vector<AppliedLoad>&);
    // Each joint's load at the forward-dynamics accelerations, from id_'s at q'' = 0.
    void updateJointLoads(const Model& model);
    // loads_ as one load per body (the recursion then reads a dozen, not a load per path stop).
    void sumLoadsPerBody(const Model& model);
    InverseDynamicsData id_;
    std::vector<AppliedLoad> loads_;  // the frame's body loads: external, then muscles and actuators (capacity reserved)
    MassMatrixData mass_;
    Eigen::MatrixXd massMatrix_;
    SparseCholesky factor_;
    Eigen::VectorXd mobility_, zero_, bias_, qddot_;
    // Per body: the part of its spatial acceleration linear in q'', and what its subtree's joints pass inward (G).
    std::vector<Eigen::Matrix<double, 6, 1>> acceleration_, outboard_;
    std::vector<JointLoad> jointLoads_;
    std::vector<Eigen::Vector3d> bodyForce_, bodyTorque_;
    std::vector<AppliedLoad> bodyLoads_;
    std::vector<ReactionLoad> reactions_;
};

// [rt] One frame. muscleForces: each model muscle's tension (N, model
// order); actuatorForces: each problem actuator's force (N, or N m for a
// rotational one: the actuation, not the control); externalLoads: the
// ExternalLoads' loads at this frame. Returns one load per reaction spec.
// Allocates nothing while the external loads fit the capacity reserved for
// them (kMaxExternalLoads).
const std::vector<ReactionLoad>& calcJointReactions(const JointReactionProblem& problem, JointReactionData& data, const Eigen::VectorXd& q,
                                                    const Eigen::VectorXd& qdot, const Eigen::VectorXd& muscleForces,
                                                    const Eigen::VectorXd& actuatorForces, const std::vector<AppliedLoad>& externalLoads);

// External loads one frame may carry without an allocation (plates, feet, a few more).
inline constexpr std::size_t kMaxExternalLoads = 64;

}  // namespace rtmsk
