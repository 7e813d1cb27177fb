#include "inverse_dynamics.hpp"

#include "error.hpp"

namespace rtmsk {

namespace {
SimTK::Vec3 toVec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
Eigen::Vector3d toEigen(const SimTK::Vec3& v) { return {v[0], v[1], v[2]}; }
}  // namespace

InverseDynamicsSolver::InverseDynamicsSolver(const Model& model)
    : model_(model), system_(model), state_(system_.updDefaultState()), coordinateU_(model.getNumCoordinates()) {
    for (const Joint& j : model.joints)
        if (j.type == JointType::Ball || j.type == JointType::Free || j.type == JointType::Gimbal)
            throw Error("inverse dynamics: joint '" + j.name + "' is a " + toString(j.type) +
                        ", whose speeds are not coordinate rates; not supported yet");
    const auto& matter = system_.getMatter();
    for (int c = 0; c < model.getNumCoordinates(); ++c) {
        const auto& mobod = matter.getMobilizedBody(system_.getCoordinateMobilizer(c));
        coordinateU_[c] = mobod.getFirstUIndex(state_) + system_.getCoordinateQIndex(c);
    }
    udot_.resize(state_.getNU());
    residual_.resize(state_.getNU());
    bodyForces_.resize(matter.getNumBodies());
    bodyAccelerations_.resize(matter.getNumBodies());
    netForce_.resize(model.bodies.size());
}

std::vector<std::string> InverseDynamicsSolver::getLabels() const {
    std::vector<std::string> labels;
    for (const auto& c : model_.coordinates) labels.push_back(c.name + (c.motionType == MotionType::Rotational ? "_moment" : "_force"));
    return labels;
}

void InverseDynamicsSolver::applyLoads(const std::vector<AppliedLoad>& loads, SimTK::Vector_<SimTK::SpatialVec>& forces) const {
    const auto& matter = system_.getMatter();
    for (const AppliedLoad& l : loads) {
        const SimTK::MobilizedBody& body = system_.getMobilizedBody(l.body);
        const SimTK::Rotation& R_GF = system_.getMobilizedBody(l.forceFrame).getBodyRotation(state_);
        const SimTK::Vec3 forceG = R_GF * toVec3(l.force);
        SimTK::Vec3 stationB(0);
        if (l.hasPoint) {
            const SimTK::Transform& X_GP = system_.getMobilizedBody(l.pointFrame).getBodyTransform(state_);
            stationB = body.getBodyTransform(state_).shiftBaseStationToFrame(X_GP * toVec3(l.point));
        }
        matter.addInStationForce(state_, body.getMobilizedBodyIndex(), stationB, forceG, forces);
        matter.addInBodyTorque(state_, body.getMobilizedBodyIndex(), R_GF * toVec3(l.torque), forces);
    }
}

void InverseDynamicsSolver::calcGeneralizedForces(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, const Eigen::VectorXd& qddot,
                                                  const std::vector<AppliedLoad>& loads, Eigen::VectorXd& tau) {
    const auto& matter = system_.getMatter();
    system_.setQ(state_, q);
    SimTK::Vector& u = state_.updU();
    for (int c = 0; c < model_.getNumCoordinates(); ++c) {
        u[coordinateU_[c]] = qdot[c];
        udot_[coordinateU_[c]] = qddot[c];
    }
    system_.updSystem().realize(state_, SimTK::Stage::Velocity);
    bodyForces_.setToZero();
    // Gravity at each mass centre; only gravity and the given loads act (as
    // OpenSim's ID tool with muscles excluded on these models).
    const SimTK::Vec3 g = toVec3(model_.gravity);
    for (std::size_t b = 1; b < model_.bodies.size(); ++b) {
        const Body& body = model_.bodies[b];
        if (body.mass > 0)
            matter.addInStationForce(state_, system_.getMobilizedBodyIndex(static_cast<int>(b)), toVec3(body.massCenter), body.mass * g,
                                     bodyForces_);
    }
    applyLoads(loads, bodyForces_);
    matter.calcResidualForceIgnoringConstraints(state_, noMobilityForces_, bodyForces_, udot_, residual_);
    tau.resize(model_.getNumCoordinates());
    for (int c = 0; c < model_.getNumCoordinates(); ++c) tau[c] = residual_[coordinateU_[c]];
}

void InverseDynamicsSolver::calcJointLoads(const std::vector<AppliedLoad>& loads, std::vector<JointLoad>& out) {
    const auto& matter = system_.getMatter();
    matter.calcBodyAccelerationFromUDot(state_, udot_, bodyAccelerations_);
    // Applied loads (gravity and external) on each body, as spatial forces at
    // the body origin; rebuilt here so joint loads see exactly what ID saw.
    bodyForces_.setToZero();
    const SimTK::Vec3 g = toVec3(model_.gravity);
    for (std::size_t b = 1; b < model_.bodies.size(); ++b)
        if (model_.bodies[b].mass > 0)
            matter.addInStationForce(state_, system_.getMobilizedBodyIndex(static_cast<int>(b)), toVec3(model_.bodies[b].massCenter),
                                     model_.bodies[b].mass * g, bodyForces_);
    applyLoads(loads, bodyForces_);
    // Newton-Euler: the load a joint delivers to its child is what the child
    // needs beyond its applied loads, plus what it passes on to its own children.
    // Everything is accumulated as (moment about the ground origin, force).
    for (std::size_t b = 0; b < model_.bodies.size(); ++b) netForce_[b] = SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0));
    out.resize(model_.joints.size());
    for (auto it = model_.jointOrder.rbegin(); it != model_.jointOrder.rend(); ++it) {
        const Joint& joint = model_.joints[*it];
        const int b = joint.childBody;
        const Body& body = model_.bodies[b];
        const SimTK::MobilizedBody& mobod = system_.getMobilizedBody(b);
        const SimTK::MobilizedBodyIndex mbx = mobod.getMobilizedBodyIndex();
        const SimTK::Transform& X_GB = mobod.getBodyTransform(state_);
        const SimTK::SpatialVec& V = mobod.getBodyVelocity(state_);
        const SimTK::SpatialVec& A = bodyAccelerations_[mbx];
        const SimTK::Vec3 r = X_GB.R() * toVec3(body.massCenter);  // origin -> mass centre, in G
        const SimTK::Vec3 com = X_GB.p() + r;
        const SimTK::Vec3 aCom = A[1] + A[0] % r + V[0] % (V[0] % r);
        SimTK::Mat33 Ib;
        for (int i = 0; i < 3; ++i)
            for (int k = 0; k < 3; ++k) Ib(i, k) = body.inertia(i, k);
        const SimTK::Mat33 IG = X_GB.R().asMat33() * Ib * X_GB.R().asMat33().transpose();
        const SimTK::Vec3 F = body.mass * aCom;
        const SimTK::Vec3 Mcom = IG * A[0] + V[0] % (IG * V[0]);
        // Required spatial force about the ground origin, minus the applied one
        // (Simbody's body forces act at the body origin).
        const SimTK::Vec3 requiredMoment = Mcom + com % F;
        const SimTK::SpatialVec& applied = bodyForces_[mbx];
        const SimTK::Vec3 appliedMoment = applied[0] + X_GB.p() % applied[1];
        SimTK::Vec3 jointMoment = requiredMoment - appliedMoment + netForce_[b][0];
        SimTK::Vec3 jointForce = F - applied[1] + netForce_[b][1];
        // The parent reacts with the opposite load; pass it up the tree.
        netForce_[joint.parentBody][0] += jointMoment;
        netForce_[joint.parentBody][1] += jointForce;
        const SimTK::Vec3 center = X_GB * toVec3(joint.X_BM.p);
        JointLoad& jl = out[*it];
        jl.centerInGround = toEigen(center);
        jl.forceInGround = toEigen(jointForce);
        jl.momentInGround = toEigen(jointMoment - center % jointForce);
        jl.forceInChild = toEigen(~X_GB.R() * jointForce);
        jl.momentInChild = toEigen(~X_GB.R() * (jointMoment - center % jointForce));
    }
}

}  // namespace rtmsk
