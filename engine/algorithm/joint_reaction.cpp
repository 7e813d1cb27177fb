#include "algorithm/joint_reaction.hpp"

#include <algorithm>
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
    const int nq = model.getNumCoordinates();
    held_.assign(static_cast<std::size_t>(nq), 1);
    for (const Joint& j : model.joints)
        for (const TransformAxis& ax : j.axes)
            if (ax.coordinate >= 0 && !ax.function.isConstant()) held_[static_cast<std::size_t>(ax.coordinate)] = 0;
    for (int c = 0; c < nq; ++c)
        if (model.coordinates[static_cast<std::size_t>(c)].locked) held_[static_cast<std::size_t>(c)] = 1;
    massPattern_.assign(static_cast<std::size_t>(nq), std::vector<char>(static_cast<std::size_t>(nq), 0));
    std::vector<int> depth(model.bodies.size(), 0);
    for (int j : model.jointOrder)
        depth[static_cast<std::size_t>(model.joints[static_cast<std::size_t>(j)].childBody)] =
            depth[static_cast<std::size_t>(model.joints[static_cast<std::size_t>(j)].parentBody)] + 1;
    const auto bodyOf = [&](int c) { return model.joints[static_cast<std::size_t>(model.coordinates[static_cast<std::size_t>(c)].joint)].childBody; };
    for (int i = 0; i < nq; ++i)
        model.forEachCoordinateMoving(bodyOf(i), [&](int j) {
            massPattern_[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] = massPattern_[static_cast<std::size_t>(j)][static_cast<std::size_t>(i)] = 1;
        });
    for (int c = 0; c < nq; ++c) eliminationOrder_.push_back(c);
    std::stable_sort(eliminationOrder_.begin(), eliminationOrder_.end(),
                     [&](int a, int b) { return depth[static_cast<std::size_t>(bodyOf(a))] > depth[static_cast<std::size_t>(bodyOf(b))]; });
}

std::vector<std::string> JointReactionProblem::getReactionNames() const {
    std::vector<std::string> names;
    for (const JointReactionSpec& r : reactions_) names.push_back(model_->joints[static_cast<std::size_t>(r.joint)].name + "_on_" + r.appliedOnName + "_in_" + r.frameName);
    return names;
}

std::vector<std::string> JointReactionProblem::getColumnLabels() const {
    std::vector<std::string> labels;
    for (const std::string& root : getReactionNames())
        for (const char* suffix : kReactionColumnSuffixes) labels.push_back(root + suffix);
    return labels;
}

JointReactionData::JointReactionData(const JointReactionProblem& problem)
    : id_(problem.getModel()),
      massMatrix_(Eigen::MatrixXd::Zero(problem.getModel().getNumCoordinates(), problem.getModel().getNumCoordinates())),
      factor_(problem.massPattern_, problem.eliminationOrder_),
      mobility_(Eigen::VectorXd::Zero(problem.getModel().getNumCoordinates())),
      zero_(Eigen::VectorXd::Zero(problem.getModel().getNumCoordinates())),
      bias_(zero_),
      qddot_(zero_),
      acceleration_(problem.getModel().bodies.size(), Eigen::Matrix<double, 6, 1>::Zero()),
      outboard_(problem.getModel().bodies.size(), Eigen::Matrix<double, 6, 1>::Zero()),
      jointLoads_(problem.getModel().joints.size()),
      bodyForce_(problem.getModel().bodies.size()),
      bodyTorque_(problem.getModel().bodies.size()),
      reactions_(problem.getReactions().size()) {
    const Model& model = problem.getModel();
    // Two per stop of every muscle's path at most, two per actuator, and the external loads.
    loads_.reserve(kMaxExternalLoads + 2 * problem.getActuators().size() + 2 * static_cast<std::size_t>(kMaxPathStops) * model.muscles.size());
    bodyLoads_.reserve(model.bodies.size());
    calcMassMatrix(model, id_.getKinematics(), mass_, massMatrix_);  // sizes its scratch once
}

void JointReactionData::sumLoadsPerBody(const Model& model) {
    const auto& X = id_.getKinematics().X_GB;
    for (std::size_t b = 0; b < model.bodies.size(); ++b) bodyForce_[b].setZero(), bodyTorque_[b].setZero();
    for (const AppliedLoad& l : loads_) {
        const auto b = static_cast<std::size_t>(l.body);
        const Eigen::Matrix3d& R = X[static_cast<std::size_t>(l.forceFrame)].R;
        const Eigen::Vector3d f = l.forceFrame ? Eigen::Vector3d(R * l.force) : l.force;
        const Eigen::Vector3d p = !l.hasPoint ? X[b].p : l.pointFrame ? Eigen::Vector3d(X[static_cast<std::size_t>(l.pointFrame)] * l.point) : l.point;
        bodyForce_[b] += f;
        bodyTorque_[b] += (p - X[b].p).cross(f) + (l.forceFrame ? Eigen::Vector3d(R * l.torque) : l.torque);
    }
    bodyLoads_.clear();
    for (std::size_t b = 1; b < model.bodies.size(); ++b) {  // ground's loads move nothing
        AppliedLoad l;  // in ground, at the body's origin
        l.body = static_cast<int>(b);
        l.force = bodyForce_[b];
        l.torque = bodyTorque_[b];
        bodyLoads_.push_back(l);
    }
}

void JointReactionData::updateJointLoads(const Model& model) {
    JointReactionData& data = *this;
    using Vec6 = Eigen::Matrix<double, 6, 1>;
    const auto screw = [&](int c) { return data.mass_.screws.col(c); };
    for (int j : model.jointOrder) {  // root first: each body's acceleration from its parent's
        const Joint& joint = model.joints[static_cast<std::size_t>(j)];
        Vec6& a = data.acceleration_[static_cast<std::size_t>(joint.childBody)];
        a = data.acceleration_[static_cast<std::size_t>(joint.parentBody)];
        for (int c : joint.coordinates) a += screw(c) * data.qddot_[c];
        data.outboard_[static_cast<std::size_t>(joint.childBody)].setZero();
    }
    for (auto it = model.jointOrder.rbegin(); it != model.jointOrder.rend(); ++it) {  // leaves first
        const Joint& joint = model.joints[static_cast<std::size_t>(*it)];
        const auto b = static_cast<std::size_t>(joint.childBody);
        const Vec6 delta = data.mass_.composite[b] * data.acceleration_[b] + data.outboard_[b];  // (moment about the ground origin, force)
        // What this joint passes on to its parent's G: C_b times the part of a_b its own coordinates add.
        Vec6 own = Vec6::Zero();
        for (int c : joint.coordinates) own += screw(c) * data.qddot_[c];
        data.outboard_[static_cast<std::size_t>(joint.parentBody)] += data.mass_.composite[b] * own + data.outboard_[b];
        const JointLoad& atRest = data.id_.getJointLoads()[static_cast<std::size_t>(*it)];
        JointLoad& out = data.jointLoads_[static_cast<std::size_t>(*it)];
        out.centerInGround = atRest.centerInGround;
        out.forceInGround = atRest.forceInGround + delta.tail<3>();
        out.momentInGround = atRest.momentInGround + delta.head<3>() - atRest.centerInGround.cross(delta.tail<3>());
    }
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

    // The poses and screws first (the forces need them, and the recursion
    // below reuses them), then every force as body loads or generalized
    // forces applied through the joints.
    KinematicsData& kin = data.id_.updKinematics();
    calcPositionKinematics(model, kin, q, true);
    data.loads_.assign(externalLoads.begin(), externalLoads.end());
    data.mobility_.setZero();
    for (std::size_t m = 0; m < model.muscles.size(); ++m)
        if (const double tension = muscleForces[static_cast<Eigen::Index>(m)]; tension != 0)
            addPathTensionLoads(model, model.paths[static_cast<std::size_t>(model.muscles[m].path)], kin, q, tension, data.loads_, data.mobility_);
    for (std::size_t a = 0; a < problem.getActuators().size(); ++a)
        addActuatorLoads(model, kin, problem.getActuators()[a], actuatorForces[static_cast<Eigen::Index>(a)], data.loads_, data.mobility_);
    for (const CoordinateLimitForce& f : model.limitForces) data.mobility_[f.coordinate] += calcCoordinateLimitForce(f, q[f.coordinate], qdot[f.coordinate]);
    data.sumLoadsPerBody(model);

    // h = ID(q, q', 0) with every body load applied (gravity, velocity
    // terms, the loads' share), and with it each joint's load at q'' = 0.
    data.bias_ = calcInverseDynamicsOnPoses(model, data.id_, q, qdot, data.zero_, data.bodyLoads_);
    // Forward dynamics: M q'' = tau_applied - h, the held coordinates' rows
    // and columns the identity's (their acceleration 0).
    calcMassMatrix(model, kin, data.mass_, data.massMatrix_);
    const std::vector<char>& held = problem.getHeldCoordinates();
    for (int c = 0; c < nq; ++c) data.qddot_[c] = held[static_cast<std::size_t>(c)] ? 0.0 : data.mobility_[c] - data.bias_[c];
    if (!data.factor_.factorize(data.massMatrix_, data.zero_, held)) {  // a chain without mass: no acceleration determined
        for (ReactionLoad& r : data.reactions_) r.force = r.moment = r.point = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
        return data.reactions_;
    }
    data.factor_.solveInPlace(data.qddot_);

    // Each joint's load is affine in q'': what it carries at q'' = 0 (above),
    // plus sum over its subtree of I_k a_k, a_k = the part of body k's spatial
    // acceleration linear in q''. With the subtree inertias C, that sum is
    // C_b a_b + G_b, G_b = sum over b's child joints d of C_d s_d q''_d + G_d.
    data.updateJointLoads(model);
    const auto& X = kin.X_GB;
    for (std::size_t k = 0; k < problem.getReactions().size(); ++k) {
        const JointReactionSpec& spec = problem.getReactions()[k];
        const Joint& joint = model.joints[static_cast<std::size_t>(spec.joint)];
        const JointLoad& load = data.jointLoads_[static_cast<std::size_t>(spec.joint)];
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
