#include "algorithm/joint_reaction.hpp"

#include <limits>

#include "common/check.hpp"
#include "common/error.hpp"
#include "multibody/geometry_path.hpp"
#include "multibody/passive_force.hpp"

namespace rtmsk {

JointReactionProblem::JointReactionProblem(const Model& model, std::vector<Actuator> actuators, std::vector<JointReactionSpec> reactions)
    : model_(&model), actuators_(std::move(actuators)), reactions_(std::move(reactions)) {
    if (!model.couplers.empty())
        throw Error(model.name + ": coordinate '" + model.coordinates[static_cast<std::size_t>(model.couplers.front().dependent)].name +
                    "' is coupled to another (a CoordinateCouplerConstraint): joint reactions need forward dynamics, which with a "
                    "constraint is not supported yet");
    for (const Actuator& a : actuators_)
        if ((a.kind == Actuator::Kind::Coordinate && a.coordinate < 0) || (a.kind != Actuator::Kind::Coordinate && a.body < 0))
            throw Error("joint reactions: actuator '" + a.name + "' is not bound to the model (bindActuator)");
    for (const JointReactionSpec& r : reactions_)
        if (r.joint < 0 || r.joint >= static_cast<int>(model.joints.size()) || r.frameBody < 0 ||
            r.frameBody >= static_cast<int>(model.bodies.size()))
            throw Error("joint reactions: a reaction names joint " + std::to_string(r.joint) + " or body " + std::to_string(r.frameBody) +
                        ", which " + model.name + " does not have");
    // A coordinate that is locked is held where it is (its acceleration 0, its
    // constraint force whatever holds it); one no axis depends on moves nothing.
    std::vector<char> moves(static_cast<std::size_t>(model.getNumCoordinates()), 0);
    for (const Joint& j : model.joints)
        for (const TransformAxis& ax : j.axes)
            if (ax.coordinate >= 0 && !ax.function.isConstant()) moves[static_cast<std::size_t>(ax.coordinate)] = 1;
    for (int c = 0; c < model.getNumCoordinates(); ++c)
        if (moves[static_cast<std::size_t>(c)] && !model.coordinates[static_cast<std::size_t>(c)].locked) free_.push_back(c);
}

std::vector<std::string> JointReactionProblem::getColumnLabels() const {
    std::vector<std::string> labels;
    for (const JointReactionSpec& r : reactions_) {
        const std::string root = model_->joints[static_cast<std::size_t>(r.joint)].name + "_on_" + r.appliedOnName + "_in_" + r.frameName;
        for (const char* suffix : {"_fx", "_fy", "_fz", "_mx", "_my", "_mz", "_px", "_py", "_pz"}) labels.push_back(root + suffix);
    }
    return labels;
}

JointReactionData::JointReactionData(const JointReactionProblem& problem)
    : kin_(problem.getModel()),
      id_(problem.getModel()),
      composite_(problem.getModel().bodies.size()),
      massMatrix_(problem.getModel().getNumCoordinates(), problem.getModel().getNumCoordinates()),
      freeMass_(static_cast<Eigen::Index>(problem.getFreeCoordinates().size()), static_cast<Eigen::Index>(problem.getFreeCoordinates().size())),
      factor_(static_cast<Eigen::Index>(problem.getFreeCoordinates().size())),
      mobility_(Eigen::VectorXd::Zero(problem.getModel().getNumCoordinates())),
      zero_(Eigen::VectorXd::Zero(problem.getModel().getNumCoordinates())),
      bias_(zero_),
      freeRhs_(static_cast<Eigen::Index>(problem.getFreeCoordinates().size())),
      qddot_(zero_),
      reactions_(problem.getReactions().size()) {
    const Model& model = problem.getModel();
    // Two per stop of every muscle's path at most, two per actuator, and the external loads.
    loads_.reserve(kMaxExternalLoads + 2 * problem.getActuators().size() + 2 * static_cast<std::size_t>(kMaxPathStops) * model.muscles.size());
}

const std::vector<ReactionLoad>& calcJointReactions(const JointReactionProblem& problem, JointReactionData& data, const Eigen::VectorXd& q,
                                                    const Eigen::VectorXd& qdot, const Eigen::VectorXd& muscleForces,
                                                    const Eigen::VectorXd& actuatorForces, const std::vector<AppliedLoad>& externalLoads) {
    const Model& model = problem.getModel();
    const int nq = model.getNumCoordinates();
    checkSize("calcJointReactions", "q", q.size(), nq);
    checkSize("calcJointReactions", "qdot", qdot.size(), nq);
    checkSize("calcJointReactions", "muscleForces", muscleForces.size(), model.muscles.size());
    checkSize("calcJointReactions", "actuatorForces", actuatorForces.size(), problem.getActuators().size());
    checkSize("calcJointReactions", "the workspace's reactions", data.reactions_.size(), problem.getReactions().size());

    // The poses and screws first (the forces need them; each recursion below
    // forms them again from q), then every force as body loads or
    // generalized forces applied through the joints.
    KinematicsData& kin = data.kin_;
    calcPositionKinematics(model, kin, q, true);
    data.loads_.assign(externalLoads.begin(), externalLoads.end());
    data.mobility_.setZero();
    for (std::size_t m = 0; m < model.muscles.size(); ++m)
        if (const double tension = muscleForces[static_cast<Eigen::Index>(m)]; tension != 0)
            addPathTensionLoads(model, model.paths[static_cast<std::size_t>(model.muscles[m].path)], kin, q, tension, data.loads_, data.mobility_);
    for (std::size_t a = 0; a < problem.getActuators().size(); ++a)
        addActuatorLoads(model, kin, problem.getActuators()[a], actuatorForces[static_cast<Eigen::Index>(a)], data.loads_, data.mobility_);
    for (const CoordinateLimitForce& f : model.limitForces) data.mobility_[f.coordinate] += calcCoordinateLimitForce(f, q[f.coordinate], qdot[f.coordinate]);

    // Forward dynamics: M q'' = tau_applied - h, where h = ID(q, q', 0) with
    // every body load applied (gravity, velocity terms, the loads' share).
    calcMassMatrix(model, kin, data.composite_, data.massMatrix_);
    data.bias_ = calcInverseDynamics(model, data.id_, q, qdot, data.zero_, data.loads_);
    const std::vector<int>& free = problem.getFreeCoordinates();
    const auto nf = static_cast<Eigen::Index>(free.size());
    for (Eigen::Index i = 0; i < nf; ++i) {
        const int ci = free[static_cast<std::size_t>(i)];
        data.freeRhs_[i] = data.mobility_[ci] - data.bias_[ci];
        for (Eigen::Index j = 0; j < nf; ++j) data.freeMass_(i, j) = data.massMatrix_(ci, free[static_cast<std::size_t>(j)]);
    }
    data.factor_.compute(data.freeMass_);
    data.qddot_.setZero();
    if (data.factor_.info() != Eigen::Success) {  // a chain without mass: no acceleration determined
        for (ReactionLoad& r : data.reactions_) r.force = r.moment = r.point = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
        return data.reactions_;
    }
    data.factor_.solveInPlace(data.freeRhs_);
    for (Eigen::Index i = 0; i < nf; ++i) data.qddot_[free[static_cast<std::size_t>(i)]] = data.freeRhs_[i];

    // What each joint transmits to its child with those accelerations.
    calcInverseDynamics(model, data.id_, q, qdot, data.qddot_, data.loads_);
    const auto& X = data.id_.getKinematics().X_GB;
    for (std::size_t k = 0; k < problem.getReactions().size(); ++k) {
        const JointReactionSpec& spec = problem.getReactions()[k];
        const Joint& joint = model.joints[static_cast<std::size_t>(spec.joint)];
        const JointLoad& load = data.id_.getJointLoads()[static_cast<std::size_t>(spec.joint)];
        Eigen::Vector3d force = load.forceInGround, moment = load.momentInGround, point = load.centerInGround;
        if (!spec.onChild) {  // equal and opposite on the parent, moved to F's origin
            const Eigen::Vector3d atF = X[static_cast<std::size_t>(joint.parentBody)] * joint.X_PF.p;
            moment = -(moment + (point - atF).cross(force));
            force = -force;
            point = atF;
        }
        const Transform frame = X[static_cast<std::size_t>(spec.frameBody)] * spec.frameInBody;
        ReactionLoad& out = data.reactions_[k];
        out.force = frame.R.transpose() * force;
        out.moment = frame.R.transpose() * moment;
        out.point = frame.R.transpose() * (point - frame.p);
    }
    return data.reactions_;
}

}  // namespace rtmsk
