#pragma once
// Reference joint reactions through Simbody: the same body loads and
// generalized forces applied, Simbody's own forward dynamics
// (realize(Acceleration)), then SimbodyMatterSubsystem's
// calcMobilizerReactionForces, which is what OpenSim's JointReaction reads
// (Joint::calcReactionOnChildExpressedInGround). The independent check of
// calcJointReactions in tests and its baseline in bench_id. Allocates inside
// Simbody; no locked coordinates (Simbody would let them move).
#include <Eigen/Core>
#include <vector>

#include "multibody/loads.hpp"
#include "multibody/model.hpp"
#include "reference/simbody_system.hpp"

namespace rtmsk {

// What one mobilizer applies to its child body at M's origin, in ground.
struct SimbodyReaction {
    Eigen::Vector3d force = Eigen::Vector3d::Zero(), moment = Eigen::Vector3d::Zero(), center = Eigen::Vector3d::Zero();
};

class SimbodyJointReaction {
public:
    explicit SimbodyJointReaction(const Model& model);
    // mobilityForces: per model coordinate. Fills, per joint (file order), the
    // reaction on its child, and the accelerations Simbody's forward dynamics gave.
    void calcReactions(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, const std::vector<AppliedLoad>& loads,
                       const Eigen::VectorXd& mobilityForces, std::vector<SimbodyReaction>& reactions, Eigen::VectorXd& qddot);

private:
    const Model& model_;
    SimbodySystem system_;
    SimTK::State state_;
    std::vector<int> coordinateU_;
    SimTK::Vector_<SimTK::SpatialVec> reactionsAtM_;
};

}  // namespace rtmsk
