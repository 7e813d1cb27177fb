#include "tools/root_from_feet.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "common/error.hpp"
#include "multibody/kinematics.hpp"
#include "tools/id_tool.hpp"
#include "trial/ground_reaction_prediction.hpp"

namespace rtmsk {

namespace {

// The foot rolls on the lowest of its sole points: each weighs exp(-d / kRollBlendM),
// d its height above the lowest (each less its height with the foot flat).
constexpr double kRollBlendM = 0.005;
// The sole 2 cm below the heel and toe points (the calcn's origin and the
// toes' joint), and the toes' tip 7 cm past the joint: of 0-3.5 cm and 0-10 cm
// on walk1 and Moco's walk with their pelvis translation thrown away
// (doc/kinetics.md), these gave both trials' per-foot vertical r 0.97-0.99 and
// forward r 0.89-0.94; rolling on the toes' joint instead (no tip) sank the
// body 1.5 cm in every double support.
constexpr double kSoleBelowPointsM = 0.02, kToeTipPastJointM = 0.07;

struct RootTranslation {
    int coordinate[3] = {-1, -1, -1};  // the root joint's translations, in the order they move ground's x, y, z
};

// The free root's translations, each along one of ground's axes (OpenSim's
// pelvis_tx/ty/tz); found by moving each and watching the root body.
RootTranslation findRootTranslation(const Model& model, int rootJoint) {
    RootTranslation out;
    const Joint& joint = model.joints[static_cast<std::size_t>(rootJoint)];
    KinematicsData kin(model);
    const Eigen::VectorXd q = model.getDefaultQ();
    calcPositionKinematics(model, kin, q, false);
    const Eigen::Vector3d at = kin.X_GB[static_cast<std::size_t>(joint.childBody)].p;
    for (int c : joint.coordinates) {
        if (model.coordinates[static_cast<std::size_t>(c)].motionType != MotionType::Translational) continue;
        Eigen::VectorXd moved = q;
        moved[c] += 1;
        calcPositionKinematics(model, kin, moved, false);
        const Eigen::Vector3d d = kin.X_GB[static_cast<std::size_t>(joint.childBody)].p - at;
        Eigen::Index axis = 0;
        d.cwiseAbs().maxCoeff(&axis);
        if (std::abs(d[axis] - 1) > 1e-9 || (d - Eigen::Vector3d::Unit(axis)).norm() > 1e-9 || out.coordinate[axis] >= 0)
            throw Error("model " + model.sourceFile + ": the root joint '" + joint.name + "' translates along axes other than ground's x, y, z " +
                        "(coordinate '" + model.coordinates[static_cast<std::size_t>(c)].name + "'): its translation cannot be rebuilt from the feet");
        out.coordinate[axis] = c;
    }
    for (int a = 0; a < 3; ++a)
        if (out.coordinate[a] < 0) throw Error("model " + model.sourceFile + ": the root joint '" + joint.name + "' has no translation along ground's axis " +
                                               std::to_string(a));
    return out;
}

// Each foot's sole points: under its heel point, under its toe point (the
// toes' joint) and the toes' tip, kSoleBelowPointsM below the points along
// the foot's vertical, the tip kToeTipPastJointM ahead of the joint; with the
// model at its default pose (the foot flat) their heights over the lowest.
constexpr int kSolePoints = 3;
struct FootSole {
    Eigen::Vector3d downInCalcn[2], forwardInToes[2];  // the foot's down and forward, in its calcn's and toes' frames
    double flatHeight[2][kSolePoints] = {};
};
void calcSolePoints(const GaitFeet& feet, const KinematicsData& kin, const FootPoints& points, const FootSole& sole, int f,
                    Eigen::Vector3d out[kSolePoints]) {
    const Eigen::Vector3d down = kSoleBelowPointsM * (kin.X_GB[static_cast<std::size_t>(feet.feet[f].calcn)].R * sole.downInCalcn[f]);
    out[0] = points.heel[f] + down;
    out[1] = points.toe[f] + down;
    out[2] = out[1] + kToeTipPastJointM * (kin.X_GB[static_cast<std::size_t>(feet.feet[f].toeBody)].R * sole.forwardInToes[f]);
}
FootSole calcFootSole(const Model& model, const GaitFeet& feet, const Eigen::Vector3d& up) {
    KinematicsData kin(model);
    calcPositionKinematics(model, kin, model.getDefaultQ(), false);
    FootPoints points;
    calcFootPoints(model, feet, kin, points);
    FootSole sole;
    for (int f = 0; f < 2; ++f) {
        sole.downInCalcn[f] = -(kin.X_GB[static_cast<std::size_t>(feet.feet[f].calcn)].R.transpose() * up);
        Eigen::Vector3d forward = points.toe[f] - points.heel[f];
        forward -= forward.dot(up) * up;
        sole.forwardInToes[f] = kin.X_GB[static_cast<std::size_t>(feet.feet[f].toeBody)].R.transpose() * forward.normalized();
        Eigen::Vector3d p[kSolePoints];
        calcSolePoints(feet, kin, points, sole, f, p);
        double lowest = 1e300;
        for (int i = 0; i < kSolePoints; ++i) lowest = std::min(lowest, p[i].dot(up));
        for (int i = 0; i < kSolePoints; ++i) sole.flatHeight[f][i] = p[i].dot(up) - lowest;
    }
    return sole;
}

}  // namespace

Table rebuildRootFromFeet(const Model& model, const Table& coordinates, double cutoffHz, double floorHeight, bool onTreadmill,
                          const GaitEventSettings& settings, const std::string& file, std::vector<std::string>* warnings) {
    const int rootJoint = findFreeRootJoint(model);
    const GaitFeet feet = findGaitFeet(model);
    const RootTranslation root = findRootTranslation(model, rootJoint);
    const Eigen::Vector3d up = -model.gravity.normalized();
    Table out = coordinates;
    int column[3];
    for (int a = 0; a < 3; ++a) {
        const std::string& name = model.coordinates[static_cast<std::size_t>(root.coordinate[a])].name;
        column[a] = out.findColumn(name);
        if (column[a] < 0) {  // a table without it: the column is added
            out.labels.push_back(name);
            out.data.conservativeResize(Eigen::NoChange, out.data.cols() + 1);
            out.data.col(out.data.cols() - 1).setConstant(model.coordinates[static_cast<std::size_t>(root.coordinate[a])].defaultValue);
            column[a] = static_cast<int>(out.labels.size()) - 1;
        }
    }
    const Eigen::Index n = coordinates.time.size();
    Eigen::Vector3d start;
    for (int a = 0; a < 3; ++a) start[a] = out.data(0, column[a]);
    // The motion with the root held at the origin: the feet relative to it.
    Table held = out;
    for (int a = 0; a < 3; ++a) held.data.col(column[a]).setZero();
    const CoordinateTrajectories traj = prepareCoordinates(model, held, cutoffHz, file, warnings);
    KinematicsData kin(model);
    const int nq = model.getNumCoordinates();
    Eigen::VectorXd q(nq), qd(nq), qdd(nq);
    std::vector<GaitSignals> signals(static_cast<std::size_t>(n));
    const FootSole footSole = calcFootSole(model, feet, up);
    std::vector<std::array<std::array<Eigen::Vector3d, kSolePoints>, 2>> sole(static_cast<std::size_t>(n));
    FootPoints points;
    for (Eigen::Index k = 0; k < n; ++k) {
        traj.calc(model, coordinates.time[k], q, qd, qdd);
        calcPositionKinematics(model, kin, q, true);
        calcGaitSignals(model, feet, kin, qd, signals[static_cast<std::size_t>(k)]);
        calcFootPoints(model, feet, kin, points);
        for (int f = 0; f < 2; ++f) calcSolePoints(feet, kin, points, footSole, f, sole[static_cast<std::size_t>(k)][static_cast<std::size_t>(f)].data());
    }
    const std::vector<SupportPhase> phases = calcSupportPhases(detectGaitEvents(GaitEventSource::Zeni, coordinates.time, signals, settings), coordinates.time);
    // Each sole point's weight as the contact at a frame, and the contact's height above its flat place.
    const auto weighContact = [&](Eigen::Index k, int f, double w[kSolePoints]) {
        double h[kSolePoints], lowest = 1e300, sum = 0;
        for (int i = 0; i < kSolePoints; ++i)
            h[i] = sole[static_cast<std::size_t>(k)][static_cast<std::size_t>(f)][static_cast<std::size_t>(i)].dot(up) - footSole.flatHeight[f][i],
            lowest = std::min(lowest, h[i]);
        for (int i = 0; i < kSolePoints; ++i) sum += w[i] = std::exp(-(h[i] - lowest) / kRollBlendM);
        for (int i = 0; i < kSolePoints; ++i) w[i] /= sum;
        return lowest;
    };
    std::vector<Eigen::Vector3d> velocity(static_cast<std::size_t>(n), Eigen::Vector3d::Zero());
    int framesWithoutStance = 0;  // the velocity held through them
    for (Eigen::Index k = 0; k < n; ++k) {
        const SupportPhase& phase = phases[static_cast<std::size_t>(k)];
        const Eigen::Index a = std::max<Eigen::Index>(k - 1, 0), b = std::min<Eigen::Index>(k + 1, n - 1);
        const double dt = coordinates.time[b] - coordinates.time[a];
        double weight[2] = {phase.stance[0] ? 1.0 : 0.0, phase.stance[1] ? 1.0 : 0.0};
        if (phase.stance[0] && phase.stance[1] && phase.trailing >= 0) {
            weight[phase.trailing] = 1 - phase.progress;
            weight[1 - phase.trailing] = phase.progress;
        }
        Eigen::Vector3d v = Eigen::Vector3d::Zero();
        double total = 0;
        for (int f = 0; f < 2; ++f) {
            if (weight[f] <= 0 || dt <= 0) continue;
            double w[kSolePoints];
            weighContact(k, f, w);
            // The contact's velocity relative to the root, its sole points weighted as at this frame.
            Eigen::Vector3d rel = Eigen::Vector3d::Zero();
            for (int i = 0; i < kSolePoints; ++i)
                rel += w[i] * (sole[static_cast<std::size_t>(b)][static_cast<std::size_t>(f)][static_cast<std::size_t>(i)] -
                               sole[static_cast<std::size_t>(a)][static_cast<std::size_t>(f)][static_cast<std::size_t>(i)]) / dt;
            v -= weight[f] * rel, total += weight[f];
        }
        if (total > 0) {
            velocity[static_cast<std::size_t>(k)] = v / total;
        } else {
            ++framesWithoutStance;
            velocity[static_cast<std::size_t>(k)] = k > 0 ? velocity[static_cast<std::size_t>(k - 1)] : Eigen::Vector3d::Zero();
        }
    }
    if (framesWithoutStance == n)
        throw makeError(file, 0, "no foot stands in any frame (no gait events from the kinematics): the root cannot be rebuilt from the feet");
    // The root's path: the velocity integrated from the first frame's position.
    std::vector<Eigen::Vector3d> path(static_cast<std::size_t>(n));
    path[0] = start;
    for (Eigen::Index k = 1; k < n; ++k)
        path[static_cast<std::size_t>(k)] = path[static_cast<std::size_t>(k - 1)] +
                                            0.5 * (coordinates.time[k] - coordinates.time[k - 1]) * (velocity[static_cast<std::size_t>(k - 1)] + velocity[static_cast<std::size_t>(k)]);
    // The floor is level: the stance feet's contact heights' trend over the
    // trial (the integrated errors of the joint angles) taken out, a constant
    // vertical velocity that changes no force.
    const auto contactHeights = [&](auto&& use) {
        for (Eigen::Index k = 0; k < n; ++k)
            for (int f = 0; f < 2; ++f) {
                if (!phases[static_cast<std::size_t>(k)].stance[f]) continue;
                double w[kSolePoints];
                use(coordinates.time[k] - coordinates.time[0], weighContact(k, f, w) + path[static_cast<std::size_t>(k)].dot(up));
            }
    };
    double st = 0, sh = 0, stt = 0, sth = 0, count = 0;
    contactHeights([&](double t, double h) { st += t, sh += h, stt += t * t, sth += t * h, ++count; });
    const double slope = count > 1 && count * stt - st * st > 1e-12 ? (count * sth - st * sh) / (count * stt - st * st) : 0;
    for (Eigen::Index k = 0; k < n; ++k) path[static_cast<std::size_t>(k)] -= slope * (coordinates.time[k] - coordinates.time[0]) * up;
    // The height: the stance feet's lowest contact point over the trial on the floor.
    double lowest = 1e300;
    contactHeights([&](double, double h) { lowest = std::min(lowest, h); });
    if (onTreadmill) {
        // The belt carries the feet back: the body's mean horizontal velocity (a constant, no force) taken out, its mean place the first frame's.
        const double t0 = coordinates.time[0], span = coordinates.time[n - 1] - t0;
        Eigen::Vector3d drift = (path[static_cast<std::size_t>(n - 1)] - path[0]) / (span > 0 ? span : 1);
        drift -= drift.dot(up) * up;
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (Eigen::Index k = 0; k < n; ++k) mean += path[static_cast<std::size_t>(k)] - (coordinates.time[k] - t0) * drift;
        mean /= static_cast<double>(n);
        Eigen::Vector3d shift = start - mean;
        shift -= shift.dot(up) * up;
        for (Eigen::Index k = 0; k < n; ++k) path[static_cast<std::size_t>(k)] += shift - (coordinates.time[k] - t0) * drift;
    }
    const Eigen::Vector3d lift = (floorHeight - lowest) * up;
    for (Eigen::Index k = 0; k < n; ++k)
        for (int a = 0; a < 3; ++a) out.data(k, column[a]) = path[static_cast<std::size_t>(k)][a] + lift[a];
    if (framesWithoutStance > 0 && warnings)
        warnings->push_back(file + ": " + std::to_string(framesWithoutStance) + " of " + std::to_string(n) +
                            " frames have no foot in stance: the rebuilt root keeps its velocity through them");
    return out;
}

}  // namespace rtmsk
