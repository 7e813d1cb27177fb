#include "reference/simbody_inverse_dynamics.hpp"

#include "common/error.hpp"

namespace rtmsk {

namespace {
SimTK::Vec3 toVec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
}  // namespace

SimbodyInverseDynamics::SimbodyInverseDynamics(const Model& model)
    : model_(model), system_(model), state_(system_.updDefaultState()), coordinateU_(model.getNumCoordinates()) {
    for (const Joint& j : model.joints)
        if (j.type == JointType::Ball || j.type == JointType::Free || j.type == JointType::Gimbal)
            throw Error("Simbody inverse dynamics: joint '" + j.name + "' is a " + toString(j.type) +
                        ", whose speeds are not coordinate rates; not supported yet");
    const auto& matter = system_.getMatter();
    for (int c = 0; c < model.getNumCoordinates(); ++c) {
        const auto& mobod = matter.getMobilizedBody(system_.getCoordinateMobilizer(c));
        coordinateU_[c] = mobod.getFirstUIndex(state_) + system_.getCoordinateQIndex(c);
    }
    udot_.resize(state_.getNU());
    residual_.resize(state_.getNU());
    bodyForces_.resize(matter.getNumBodies());
}

void SimbodyInverseDynamics::applyLoads(const std::vector<AppliedLoad>& loads, SimTK::Vector_<SimTK::SpatialVec>& forces) const {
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

void SimbodyInverseDynamics::calcGeneralizedForces(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, const Eigen::VectorXd& qddot,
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

}  // namespace rtmsk
