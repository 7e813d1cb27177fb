#pragma once
// Builds the Simbody MultibodySystem for a Model, as OpenSim would build it:
// CustomJoints become FunctionBased mobilizers, the other joints Simbody's
// own mobilizers, couplers CoordinateCoupler constraints. It serves ID (mass
// matrix, residual forces), independent cross-checks of our kinematics, and the
// Simbody Assembler baseline that OpenSim's IK tool runs.
#include <Simbody.h>

#include <memory>
#include <vector>

#include "multibody/model.hpp"

namespace rtmsk {

class SimbodySystem {
public:
    explicit SimbodySystem(const Model& model);
    SimbodySystem(const SimbodySystem&) = delete;
    SimbodySystem& operator=(const SimbodySystem&) = delete;

    SimTK::MultibodySystem& updSystem() { return system_; }
    const SimTK::SimbodyMatterSubsystem& getMatter() const { return matter_; }
    SimTK::State& updDefaultState() { return state_; }
    const SimTK::MobilizedBody& getMobilizedBody(int body) const { return matter_.getMobilizedBody(mobodOfBody_[body]); }
    SimTK::MobilizedBodyIndex getMobilizedBodyIndex(int body) const { return mobodOfBody_[body]; }
    // Where coordinate c lives in Simbody: its mobilizer and its q within it.
    SimTK::MobilizedBodyIndex getCoordinateMobilizer(int c) const { return coordinateMobod_[c]; }
    SimTK::MobilizerQIndex getCoordinateQIndex(int c) const { return coordinateQ_[c]; }

    void setQ(SimTK::State& state, const Eigen::VectorXd& q) const;
    // As OpenSim's AssemblySolver sets up an Assembler: locked coordinates
    // held, clamped ones kept within their range.
    void restrictAssembler(SimTK::Assembler& assembler) const;
    Eigen::VectorXd getQ(const SimTK::State& state) const;

    // Forces the caller sets before realizing Dynamics (a Force::Custom that
    // adds them): body forces per mobilized body, mobility forces per u. Sized
    // for this system. Realizing after a change needs the state invalidated
    // from Dynamics on (a new q or u does that).
    SimTK::Vector_<SimTK::SpatialVec>& updAppliedBodyForces();
    SimTK::Vector& updAppliedMobilityForces();

private:
    struct AppliedForces;
    const Model& model_;
    SimTK::MultibodySystem system_;
    SimTK::SimbodyMatterSubsystem matter_;
    SimTK::GeneralForceSubsystem forces_;
    std::vector<SimTK::MobilizedBodyIndex> mobodOfBody_;
    std::vector<SimTK::MobilizedBodyIndex> coordinateMobod_;
    std::vector<SimTK::MobilizerQIndex> coordinateQ_;
    SimTK::State state_;
    AppliedForces* applied_ = nullptr;  // owned by Simbody's force subsystem
};

}  // namespace rtmsk
