#pragma once
// Ground reactions predicted from kinematics alone.
//  1. The total: the external wrench the motion needs is what ground must
//     apply to the root body through its free joint when inverse dynamics
//     runs with no external loads: the root joint's load (calcInverseDynamics'
//     joint loads). It is the exact Newton-Euler sum over all bodies,
//     sum m_i (a_Ci - g) and sum (I_i alpha_i + w_i x I_i w_i + r_Ci x m_i (a_Ci - g)),
//     at no cost beyond inverse dynamics: none of OpenSimRT's three errors
//     (origin for mass centre, body-frame inertia times a ground acceleration,
//     the missing r x m (a - g)) can arise.
//  2. The split between the feet: in single support the stance foot carries
//     the total. Through double support each foot's centre of pressure rolls
//     forward (the trailing foot's from where it was at the leading heel
//     strike to past its toe, the leading foot's from its heel toward its
//     middle); the trailing vertical force is
//     what balances the total's moment on the lever between those points
//     (the smooth transition of Ren, Jones and Howard 2008, a smooth step of
//     the double support's progress, where the lever is too short); forward,
//     each foot's force points at the mass centre, the remainder shared as
//     the vertical is; sideways the total is shared as the vertical is; the
//     trailing free moment falls along the smooth step; the leading foot
//     carries the rest of the total wrench, at its own centre of pressure.
//  3. Each foot's centre of pressure on the floor plane from its wrench (a
//     wrench has one point on a plane where its moment is vertical: the free
//     moment), kept on the foot's footprint (heel to past the toes).
// What it assumes and where it breaks (flight, jumps, hands on a rail) is in
// doc/kinetics.md.
#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "algorithm/inverse_dynamics.hpp"
#include "trial/gait_events.hpp"

namespace rtmsk {

// A wrench with its moment about the ground origin, in ground.
struct GroundWrench {
    Eigen::Vector3d force = Eigen::Vector3d::Zero(), moment = Eigen::Vector3d::Zero();
};

// The root joint (its parent ground), refused unless it is free: six coordinates.
int findFreeRootJoint(const Model& model);
// [rt] After calcInverseDynamics with no external loads: the wrench ground applies through the root joint.
GroundWrench calcTotalExternalWrench(const InverseDynamicsData& id, int rootJoint);

// A foot's load as OpenSim's GRF columns: force, its point on the floor, the
// free moment (about the vertical), all in ground.
struct FootGroundReaction {
    Eigen::Vector3d force = Eigen::Vector3d::Zero(), point = Eigen::Vector3d::Zero(), torque = Eigen::Vector3d::Zero();
};
// OpenSim's GRF columns for the two feet, 9 each (right, then left):
// ground_force_{r,l}_v{x,y,z}, ground_force_{r,l}_p{x,y,z}, ground_torque_{r,l}_{x,y,z}.
std::vector<std::string> getFootLoadLabels();

// [rt] The point on the plane up . p = floorHeight where the wrench's moment is
// along up; false (point unset) when the force along up is under minUpN.
bool calcCentreOfPressure(const GroundWrench& w, const Eigen::Vector3d& up, double floorHeight, double minUpN, Eigen::Vector3d& point,
                          Eigen::Vector3d& freeTorque);

// Offline, from events: the phase at each time (the double support's end known).
std::vector<SupportPhase> calcSupportPhases(const std::vector<GaitEvent>& events, const Eigen::VectorXd& time);

struct GroundReactionSplitSettings {
    double floorHeight = 0;  // m along up
    double minLoadN = 20;    // below this a foot's point is its footprint's centre
};

// [rt] A wrench as one foot's load: the force, at the centre of pressure on
// the floor kept on the foot's footprint (3 cm behind the heel to 7 cm past
// the toe point, 5 cm to each side; the footprint's middle when the force
// along up is under settings.minLoadN), and the free moment left about it.
void placeWrenchOnFoot(const GroundWrench& w, const Eigen::Vector3d& heel, const Eigen::Vector3d& toe, const Eigen::Vector3d& up,
                       const GroundReactionSplitSettings& settings, FootGroundReaction& out);

// [rt] The split, frame by frame (it keeps the trailing foot's load at the
// leading heel strike). heel, toe: the feet's points in ground. Trivially
// copyable: a pipeline stage hands its state on by copying it.
class GroundReactionSplitter {
public:
    explicit GroundReactionSplitter(const GroundReactionSplitSettings& settings) : settings_(settings) {}
    void update(const GroundWrench& total, const SupportPhase& phase, const Eigen::Vector3d heel[2], const Eigen::Vector3d toe[2],
                const Eigen::Vector3d& up, const Eigen::Vector3d& forward, const Eigen::Vector3d& massCenter, FootGroundReaction out[2]);
    const GroundReactionSplitSettings& getSettings() const { return settings_; }

private:
    GroundReactionSplitSettings settings_;
    bool inDoubleSupport_ = false;
    int trailing_ = -1;
    double trailUp0_ = 0, trailTorqueUp0_ = 0;  // the trailing foot's vertical force and free moment at the leading heel strike
    double trailPointAlong_ = 0, trailPointAcross_ = 0;  // the trailing point in its footprint's axes
};

// [rt] The feet's heel and toe points in ground at a pose (the splitter's
// inputs), and the bodies' mass centre.
struct FootPoints {
    Eigen::Vector3d heel[2], toe[2], massCenter = Eigen::Vector3d::Zero();
};
void calcFootPoints(const Model& model, const GaitFeet& feet, const KinematicsData& kin, FootPoints& out);

// [rt] Plate-free kinetics frame by frame, as the live pipeline runs it: the
// feet's signals, the causal gait tracker and, when predicting, the total
// and its split. One for every use (the dynamics stage, the benchmark, the
// tests), so what is measured is what runs.
class LiveGroundReactions {
public:
    // Throws naming the reason when the model has no feet (or, predicting, no free root).
    LiveGroundReactions(const Model& model, bool predict);
    // After calcInverseDynamics on this frame's pose (its kinematics carry the
    // rates; predicting, with no external loads: its root load is the total),
    // qd that pose's rates.
    void update(double time, const InverseDynamicsData& id, const Eigen::VectorXd& qd);
    const GaitPhaseTracker& getTracker() const { return tracker_; }
    const GaitFeet& getFeet() const { return feet_; }
    const FootGroundReaction* getLoads() const { return loads_; }  // valid when predicting
    // [rt] loads.source = "auto", after update(): the feet to predict beside
    // the plates are those in stance that no loaded plate carries. One foot
    // predicted takes what the total leaves after the plates' wrench
    // (platesTotal, about the ground origin, every plate load applied: exact
    // where the total is, and the root then carries nothing); both predicted
    // (double support on no plate) take the split's loads. getLoads() then
    // holds the predicted feet's loads (the others' are zero). Returns how
    // many feet are predicted.
    int calcLoadsBesidePlates(const bool onPlate[2], const GroundWrench& platesTotal, bool predicted[2]);
    // The state that must travel with a hand-over (trivially copyable parts only).
    static constexpr std::size_t kStateBytes = sizeof(GaitPhaseTracker) + sizeof(GroundReactionSplitter);
    void saveState(std::byte* out) const;
    void restoreState(const std::byte* in);  // nullptr: afresh
private:
    const Model& model_;
    GaitFeet feet_;
    bool predict_;
    int root_ = -1;
    double mass_ = 0;
    GaitPhaseTracker tracker_;
    GroundReactionSplitter splitter_{{0, 20}};
    GaitSignals signals_;
    FootPoints points_;
    GroundWrench total_;
    FootGroundReaction loads_[2];
};

}  // namespace rtmsk
