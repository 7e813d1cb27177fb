#include "reference/simbody_joint_reaction.hpp"

#include "common/error.hpp"

namespace rtmsk {

namespace {
SimTK::Vec3 toVec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
Eigen::Vector3d toEigen(const SimTK::Vec3& v) { return {v[0], v[1], v[2]}; }
}  // namespace

SimbodyJointReaction::SimbodyJointReaction(const Model& model)
    : model_(model), system_(model), state_(system_.updDefaultState()), coordinateU_(model.getNumCoordinates()) {
    for (const Joint& j : model.joints)
        if (j.type == JointType::Ball || j.type == JointType::Free || j.type == JointType::Gimbal)
            throw Error("Simbody joint reactions: joint '" + j.name + "' is a " + toString(j.type) + ", whose speeds are not coordinate rates");
    for (const Coordinate& c : model.coordinates)
        if (c.locked) throw Error("Simbody joint reactions: coordinate '" + c.name + "' is locked; the reference lets nothing be held");
    const auto& matter = system_.getMatter();
    for (int c = 0; c < model.getNumCoordinates(); ++c)
        coordinateU_[c] = matter.getMobilizedBody(system_.getCoordinateMobilizer(c)).getFirstUIndex(state_) + system_.getCoordinateQIndex(c);
}

void SimbodyJointReaction::calcReactions(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, const std::vector<AppliedLoad>& loads,
                                         const Eigen::VectorXd& mobilityForces, std::vector<SimbodyReaction>& reactions, Eigen::VectorXd& qddot) {
    const auto& matter = system_.getMatter();
    system_.setQ(state_, q);
    for (int c = 0; c < model_.getNumCoordinates(); ++c) state_.updU()[coordinateU_[c]] = qdot[c];
    system_.updSystem().realize(state_, SimTK::Stage::Velocity);
    SimTK::Vector_<SimTK::SpatialVec>& body = system_.updAppliedBodyForces();
    SimTK::Vector& mobility = system_.updAppliedMobilityForces();
    body.setToZero();
    mobility.setToZero();
    for (const AppliedLoad& l : loads) {
        const SimTK::MobilizedBody& b = system_.getMobilizedBody(l.body);
        const SimTK::Rotation& R_GF = system_.getMobilizedBody(l.forceFrame).getBodyRotation(state_);
        SimTK::Vec3 stationB(0);
        if (l.hasPoint) stationB = b.getBodyTransform(state_).shiftBaseStationToFrame(system_.getMobilizedBody(l.pointFrame).getBodyTransform(state_) * toVec3(l.point));
        matter.addInStationForce(state_, b.getMobilizedBodyIndex(), stationB, R_GF * toVec3(l.force), body);
        matter.addInBodyTorque(state_, b.getMobilizedBodyIndex(), R_GF * toVec3(l.torque), body);
    }
    for (int c = 0; c < model_.getNumCoordinates(); ++c) mobility[coordinateU_[c]] += mobilityForces[c];
    system_.updSystem().realize(state_, SimTK::Stage::Acceleration);
    matter.calcMobilizerReactionForces(state_, reactionsAtM_);
    reactions.resize(model_.joints.size());
    qddot.resize(model_.getNumCoordinates());
    for (int c = 0; c < model_.getNumCoordinates(); ++c) qddot[c] = state_.getUDot()[coordinateU_[c]];
    for (std::size_t j = 0; j < model_.joints.size(); ++j) {
        const Joint& joint = model_.joints[j];
        const SimTK::MobilizedBody& child = system_.getMobilizedBody(joint.childBody);
        const SimTK::SpatialVec& r = reactionsAtM_[child.getMobilizedBodyIndex()];
        SimbodyReaction& out = reactions[j];
        out.moment = toEigen(r[0]);
        out.force = toEigen(r[1]);
        out.center = toEigen(child.getBodyTransform(state_) * toVec3(joint.X_BM.p));
    }
}

}  // namespace rtmsk
