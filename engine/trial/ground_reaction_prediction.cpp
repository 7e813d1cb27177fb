#include "trial/ground_reaction_prediction.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>

#include "common/error.hpp"

namespace rtmsk {

int findFreeRootJoint(const Model& model) {
    int root = -1;
    for (std::size_t j = 0; j < model.joints.size(); ++j)
        if (model.joints[j].parentBody == 0) {
            if (root >= 0) throw Error("model " + model.sourceFile + ": several joints reach ground; prediction needs one free root");
            root = static_cast<int>(j);
        }
    if (root < 0) throw Error("model " + model.sourceFile + ": no joint reaches ground");
    const Joint& j = model.joints[static_cast<std::size_t>(root)];
    int free = 0;
    for (int c : j.coordinates) free += !model.coordinates[static_cast<std::size_t>(c)].locked;
    if (free != 6)
        throw Error("model " + model.sourceFile + ": the root joint '" + j.name + "' has " + std::to_string(free) +
                    " free coordinate(s), not 6: the ground's wrench on the body cannot be read from its generalised forces " +
                    "(a planar model's root carries only part of it)");
    return root;
}

std::vector<std::string> getFootLoadLabels() {
    std::vector<std::string> labels;
    for (const char* side : {"r", "l"}) {
        for (const char* a : {"x", "y", "z"}) labels.push_back(std::string("ground_force_") + side + "_v" + a);
        for (const char* a : {"x", "y", "z"}) labels.push_back(std::string("ground_force_") + side + "_p" + a);
        for (const char* a : {"x", "y", "z"}) labels.push_back(std::string("ground_torque_") + side + "_" + a);
    }
    return labels;
}

GroundWrench calcTotalExternalWrench(const InverseDynamicsData& id, int rootJoint) {
    const JointLoad& l = id.getJointLoads()[static_cast<std::size_t>(rootJoint)];
    return {l.forceInGround, l.momentInGround + l.centerInGround.cross(l.forceInGround)};
}

bool calcCentreOfPressure(const GroundWrench& w, const Eigen::Vector3d& up, double floorHeight, double minUpN, Eigen::Vector3d& point,
                          Eigen::Vector3d& freeTorque) {
    const double fUp = w.force.dot(up);
    if (!(fUp >= minUpN)) return false;
    // p = h up + x with x . up = 0; moment about p: M - p x F must be along up:
    // up x (M - p x F) = 0. With p = h up + x: up x M - h up x (up x F) - up x (x x F) = 0,
    // and up x (x x F) = x (up . F) - F (up . x) = x fUp.
    const Eigen::Vector3d upXM = up.cross(w.moment), upXupXF = up.cross(up.cross(w.force));
    const Eigen::Vector3d x = (upXM - floorHeight * upXupXF) / fUp;
    point = floorHeight * up + (x - x.dot(up) * up);
    freeTorque = (w.moment - point.cross(w.force)).dot(up) * up;
    return true;
}

std::vector<SupportPhase> calcSupportPhases(const std::vector<GaitEvent>& events, const Eigen::VectorXd& time) {
    const std::vector<FootStance> stance = calcFootStance(events, time);
    std::vector<SupportPhase> out(stance.size());
    for (std::size_t k = 0; k < stance.size(); ++k) {
        SupportPhase& p = out[k];
        p.stance[0] = stance[k].stance[0], p.stance[1] = stance[k].stance[1];
        if (!(p.stance[0] && p.stance[1])) continue;
        const double t = time[static_cast<Eigen::Index>(k)];
        // The leading foot struck last; the trailing one lifts next.
        double lastStrike[2] = {-1e300, -1e300}, nextOff[2] = {1e300, 1e300};
        for (const GaitEvent& e : events) {
            if (e.type == GaitEventType::HeelStrike && e.time <= t) lastStrike[e.foot] = std::max(lastStrike[e.foot], e.time);
            if (e.type == GaitEventType::ToeOff && e.time > t) nextOff[e.foot] = std::min(nextOff[e.foot], e.time);
        }
        const int lead = lastStrike[0] >= lastStrike[1] ? 0 : 1;
        p.trailing = 1 - lead;
        const double start = lastStrike[lead], end = nextOff[p.trailing];
        p.progress = start > -1e299 && end < 1e299 && end > start ? std::clamp((t - start) / (end - start), 0.0, 1.0) : 0.5;
    }
    return out;
}

namespace {

// A smooth step down: 1 at the leading heel strike, 0 at the trailing toe off.
double calcTransition(double progress) {
    const double s = std::clamp(progress, 0.0, 1.0);
    return 1 - s * s * (3 - 2 * s);
}

// The footprint's axes on the floor: along the heel-to-toe line, across it.
void calcFootprintAxes(const Eigen::Vector3d& heel, const Eigen::Vector3d& toe, const Eigen::Vector3d& up, Eigen::Vector3d& along,
                       Eigen::Vector3d& across, double& length) {
    Eigen::Vector3d d = toe - heel;
    d -= d.dot(up) * up;
    length = d.norm();
    along = length > 1e-6 ? Eigen::Vector3d(d / length) : Eigen::Vector3d(up.unitOrthogonal());
    across = up.cross(along);
}

constexpr double kBehindHeelM = 0.03, kBeyondToeM = 0.07, kHalfWidthM = 0.05;
constexpr double kMinLeverM = 0.15;  // the double support's lever below which the moment balance is not used
// Where the feet's forward forces point in double support: 0.2 m above the
// mass centre. Of 0, 0.1, 0.2, 0.3, 0.5 and 1 m on walk1 and Moco's walk
// (doc/kinetics.md), 0.2 m kept every foot's forward RMSE within 2 points of
// the floor; 0 m (the mass centre itself) lost 2.6 on Moco's left foot.
constexpr double kVirtualPivotAboveMassCentreM = 0.2;
// Each foot's centre of pressure through double support (roll-over): the
// trailing foot's from where it was at the leading heel strike to 3 cm past
// its toe point at its toe off, the leading foot's from its heel forward by
// 0.4 of its heel-to-toe length. Linear in the double support's progress.
// Of 0-6 cm and 0-0.1 m (and 0.3-0.5 of the length) on walk1 and Moco's
// walk (doc/kinetics.md), this pair halved the split's own vertical error
// (the split of the plates' sum: 3.2-4.3 % to 1.2-1.8 %) and put every
// foot's forward r within 0.003 of the floor; a point held fixed (the
// earlier model) overstated the trailing foot's share late in double support.
constexpr double kTrailingPointPastToeAtToeOffM = 0.03;
constexpr double kLeadingPointTravel = 0.4;

}  // namespace

void placeWrenchOnFoot(const GroundWrench& w, const Eigen::Vector3d& heel, const Eigen::Vector3d& toe, const Eigen::Vector3d& up,
                       const GroundReactionSplitSettings& settings, FootGroundReaction& out) {
    out.force = w.force;
    Eigen::Vector3d along, across;
    double length = 0;
    calcFootprintAxes(heel, toe, up, along, across, length);
    const Eigen::Vector3d floorHeel = heel - (heel.dot(up) - settings.floorHeight) * up;
    Eigen::Vector3d point, torque;
    double a = 0.5 * length, c = 0;  // the footprint's middle when the point is unknown
    if (calcCentreOfPressure(w, up, settings.floorHeight, settings.minLoadN, point, torque)) {
        a = std::clamp((point - floorHeel).dot(along), -kBehindHeelM, length + kBeyondToeM);
        c = std::clamp((point - floorHeel).dot(across), -kHalfWidthM, kHalfWidthM);
    }
    out.point = floorHeel + a * along + c * across;
    // The free moment: what is left about the point, along up (what is not
    // along up is lost where the point was clamped: the wrench said the load
    // acts off the foot).
    out.torque = (w.moment - out.point.cross(w.force)).dot(up) * up;
}

void GroundReactionSplitter::update(const GroundWrench& total, const SupportPhase& phase, const Eigen::Vector3d heel[2], const Eigen::Vector3d toe[2],
                                    const Eigen::Vector3d& up, const Eigen::Vector3d& forward, const Eigen::Vector3d& massCenter, FootGroundReaction out[2]) {
    out[0] = out[1] = FootGroundReaction{};
    const bool both = phase.stance[0] && phase.stance[1] && phase.trailing >= 0;
    if (!both) {
        inDoubleSupport_ = false;
        int foot = phase.stance[0] ? 0 : phase.stance[1] ? 1 : -1;
        if (foot < 0) {
            // No foot stands by the events: flight (the total is near zero) or a
            // missed event. The lower foot carries whatever the motion asks.
            if (total.force.dot(up) < settings_.minLoadN) return;
            foot = std::min(heel[0].dot(up), toe[0].dot(up)) <= std::min(heel[1].dot(up), toe[1].dot(up)) ? 0 : 1;
        }
        for (int f = 0; f < 2; ++f) out[f].point = heel[f] - (heel[f].dot(up) - settings_.floorHeight) * up;
        placeWrenchOnFoot(total, heel[foot], toe[foot], up, settings_, out[foot]);
        return;
    }
    const int trail = phase.trailing, lead = 1 - trail;
    Eigen::Vector3d along, across;
    double length = 0;
    calcFootprintAxes(heel[trail], toe[trail], up, along, across, length);
    const Eigen::Vector3d floorHeel = heel[trail] - (heel[trail].dot(up) - settings_.floorHeight) * up;
    if (!inDoubleSupport_ || trailing_ != trail) {
        // The leading heel strike: the trailing foot carries all of it now.
        FootGroundReaction start;
        placeWrenchOnFoot(total, heel[trail], toe[trail], up, settings_, start);
        trailUp0_ = start.force.dot(up), trailTorqueUp0_ = start.torque.dot(up);
        trailPointAlong_ = (start.point - floorHeel).dot(along), trailPointAcross_ = (start.point - floorHeel).dot(across);
        inDoubleSupport_ = true, trailing_ = trail;
    }
    FootGroundReaction& t = out[trail];
    // The trailing point rolls from where it was at the leading heel strike
    // to past its toe point by its toe off.
    const double trailAlong = trailPointAlong_ + phase.progress * (length + kTrailingPointPastToeAtToeOffM - trailPointAlong_);
    t.point = floorHeel + trailAlong * along + trailPointAcross_ * across;
    const double share = calcTransition(phase.progress);
    t.torque = share * trailTorqueUp0_ * up;
    const double totalUp = total.force.dot(up);
    // The vertical: with both points known (the trailing foot's where it was
    // at the leading heel strike, the leading foot's under its heel), the
    // total's moment about the leading point balances the trailing force on
    // its lever: d x F_trail = M - p_lead x F - T_trail, whose part across
    // the lever d gives F_trail's vertical. On a short lever (feet side by
    // side) that is ill-posed, and the smooth transition of Ren et al. 2008
    // takes over: the trailing vertical falls from its value at heel strike.
    Eigen::Vector3d leadAlong, leadAcross;
    double leadLength = 0;
    calcFootprintAxes(heel[lead], toe[lead], up, leadAlong, leadAcross, leadLength);
    const Eigen::Vector3d leadPoint = heel[lead] - (heel[lead].dot(up) - settings_.floorHeight) * up + phase.progress * kLeadingPointTravel * leadLength * leadAlong;
    const Eigen::Vector3d lever = t.point - leadPoint;
    double trailUp = share * trailUp0_;
    if (lever.norm() >= kMinLeverM) {
        const Eigen::Vector3d rest = total.moment - leadPoint.cross(total.force) - t.torque;
        trailUp = rest.cross(lever).dot(up) / lever.squaredNorm();
    }
    trailUp = std::clamp(trailUp, 0.0, std::max(totalUp, 0.0));
    const auto leanOf = [&](const Eigen::Vector3d& p) {
        Eigen::Vector3d d = massCenter + kVirtualPivotAboveMassCentreM * up - p;
        const double h = d.dot(up);
        d -= h * up;
        return h > 0.1 ? Eigen::Vector3d(d / h) : Eigen::Vector3d::Zero();
    };
    // Forward, each foot's force points at a virtual pivot above the mass
    // centre (Maus et al. 2010: walking's ground reactions intersect near a
    // point above it), the remainder of the total shared as the vertical
    // is; sideways (a small force the lean overstates), the total shared as
    // the vertical is.
    const Eigen::Vector3d lateral = forward.cross(up);
    const double leadUp = totalUp - trailUp;
    const double vShare = totalUp > 1e-9 ? trailUp / totalUp : 0.5;
    double trailAp = trailUp * leanOf(t.point).dot(forward), leadAp = leadUp * leanOf(leadPoint).dot(forward);
    const double residualAp = total.force.dot(forward) - trailAp - leadAp;
    trailAp += residualAp * vShare, leadAp += residualAp * (1 - vShare);
    const Eigen::Vector3d trailH = trailAp * forward + vShare * total.force.dot(lateral) * lateral;
    t.force = trailUp * up + trailH;
    GroundWrench rest{total.force - t.force, total.moment - (t.point.cross(t.force) + t.torque)};
    placeWrenchOnFoot(rest, heel[lead], toe[lead], up, settings_, out[lead]);
}

void calcFootPoints(const Model& model, const GaitFeet& feet, const KinematicsData& kin, FootPoints& out) {
    for (int s = 0; s < 2; ++s) {
        out.heel[s] = kin.X_GB[static_cast<std::size_t>(feet.feet[s].calcn)] * feet.feet[s].heelInCalcn;
        out.toe[s] = kin.X_GB[static_cast<std::size_t>(feet.feet[s].toeBody)] * feet.feet[s].toeInToeBody;
    }
    double mass = 0;
    out.massCenter.setZero();
    for (std::size_t b = 1; b < model.bodies.size(); ++b) {
        out.massCenter += model.bodies[b].mass * (kin.X_GB[b] * model.bodies[b].massCenter);
        mass += model.bodies[b].mass;
    }
    if (mass > 0) out.massCenter /= mass;
}

LiveGroundReactions::LiveGroundReactions(const Model& model, bool predict)
    : model_(model), feet_(findGaitFeet(model)), predict_(predict), root_(predict ? findFreeRootJoint(model) : -1) {}

void LiveGroundReactions::update(double time, const InverseDynamicsData& id, const Eigen::VectorXd& qd) {
    const KinematicsData& kin = id.getKinematics();
    calcGaitSignals(model_, feet_, kin, qd, signals_);
    GaitEvent found[4];
    tracker_.update(time, signals_, found);
    if (!predict_) return;
    calcFootPoints(model_, feet_, kin, points_);
    total_ = calcTotalExternalWrench(id, root_);
    splitter_.update(total_, tracker_.getPhase(), points_.heel, points_.toe, signals_.up, signals_.forward, points_.massCenter, loads_);
}

int LiveGroundReactions::calcLoadsBesidePlates(const bool onPlate[2], const GroundWrench& platesTotal, bool predicted[2]) {
    const SupportPhase& phase = tracker_.getPhase();
    int count = 0;
    for (int s = 0; s < 2; ++s) count += predicted[s] = phase.stance[s] && !onPlate[s];
    if (count == 1) {
        const GroundWrench rest{total_.force - platesTotal.force, total_.moment - platesTotal.moment};
        for (int s = 0; s < 2; ++s) {
            loads_[s] = FootGroundReaction{};
            // A foot pushes, never pulls: what the plates already carry beyond the total is not the other foot's.
            if (predicted[s] && rest.force.dot(signals_.up) > splitter_.getSettings().minLoadN)
                placeWrenchOnFoot(rest, points_.heel[s], points_.toe[s], signals_.up, splitter_.getSettings(), loads_[s]);
        }
        return count;
    }
    for (int s = 0; s < 2; ++s)
        if (!predicted[s]) loads_[s] = FootGroundReaction{};
    return count;
}

void LiveGroundReactions::saveState(std::byte* out) const {
    static_assert(std::is_trivially_copyable_v<GaitPhaseTracker> && std::is_trivially_copyable_v<GroundReactionSplitter>,
                  "the gait state is handed on by copying it");
    std::memcpy(out, static_cast<const void*>(&tracker_), sizeof tracker_);
    std::memcpy(out + sizeof tracker_, static_cast<const void*>(&splitter_), sizeof splitter_);
}

void LiveGroundReactions::restoreState(const std::byte* in) {
    if (!in) {
        tracker_ = GaitPhaseTracker{};
        splitter_ = GroundReactionSplitter{{0, 20}};
        return;
    }
    std::memcpy(static_cast<void*>(&tracker_), in, sizeof tracker_);
    std::memcpy(static_cast<void*>(&splitter_), in + sizeof tracker_, sizeof splitter_);
}

}  // namespace rtmsk
