#include "synthetic/synthetic_gait.hpp"

#include <cmath>
#include <random>

#include "multibody/kinematics.hpp"

namespace rtmsk {

namespace {
// Joint-angle pattern of one leg over a stride, phase in radians (0 = heel strike).
double legPattern(const std::string& base, double phase) {
    if (base == "hip_flexion") return 0.17 + 0.38 * std::cos(phase);                           // +30 to -12 deg
    if (base == "knee_angle") return -0.55 + 0.5 * std::cos(2 * phase + 0.5) - 0.05 * std::cos(phase);  // 0 to -63 deg
    if (base == "ankle_angle") return 0.1 * std::sin(phase + 0.3) - 0.05 * std::cos(2 * phase);
    if (base == "hip_adduction") return 0.06 * std::sin(phase);
    if (base == "hip_rotation") return 0.05 * std::sin(phase + 1.0);
    return 0;
}
}  // namespace

void calcSyntheticGaitPose(const Model& model, const SyntheticGaitOptions& o, double t, Eigen::VectorXd& q) {
    const double phase = 2 * M_PI * o.strideHz * t;
    q = model.getDefaultQ();
    for (int c = 0; c < model.getNumCoordinates(); ++c) {
        const std::string& n = model.coordinates[c].name;
        const bool right = n.size() > 2 && n.compare(n.size() - 2, 2, "_r") == 0;
        const bool left = n.size() > 2 && n.compare(n.size() - 2, 2, "_l") == 0;
        if (right || left) q[c] = legPattern(n.substr(0, n.size() - 2), phase + (left ? M_PI : 0.0));
        else if (n == "pelvis_tx") q[c] = o.speed * t;
        else if (n == "pelvis_ty") q[c] += 0.02 * std::cos(2 * phase);
        else if (n == "pelvis_tilt") q[c] = 0.05 * std::sin(2 * phase);
        else if (n == "pelvis_list") q[c] = 0.05 * std::sin(phase);
        else if (n == "pelvis_rotation") q[c] = 0.08 * std::sin(phase);
        else if (n == "lumbar_extension") q[c] = -0.05 + 0.03 * std::sin(2 * phase);
        const auto& co = model.coordinates[c];
        if (co.clamped) q[c] = std::clamp(q[c], co.rangeMin, co.rangeMax);
        if (co.locked) q[c] = co.defaultValue;
    }
    model.applyCouplers(q);
}

SyntheticTrial makeSyntheticGait(const Model& model, const SyntheticGaitOptions& o) {
    const int nf = std::max(1, static_cast<int>(std::lround(o.duration * o.rate)));
    const int nm = static_cast<int>(model.markers.size());
    SyntheticTrial trial;
    trial.qTrue.resize(nf, model.getNumCoordinates());
    auto& m = trial.markers;
    m.sourceFile = "synthetic gait (" + model.name + ")";
    m.dataRate = o.rate;
    m.units = "m";
    for (const auto& mk : model.markers) m.names.push_back(mk.name);
    m.time.resize(nf);
    m.xyz.resize(nf, 3 * nm);
    std::mt19937 rng(o.seed);
    std::normal_distribution<double> noise(0.0, o.noiseStdDev);
    KinematicsData kin(model);
    for (int f = 0; f < nf; ++f) {
        const double t = f / o.rate;
        Eigen::VectorXd q(model.getNumCoordinates());
        calcSyntheticGaitPose(model, o, t, q);
        trial.qTrue.row(f) = q.transpose();
        m.time[f] = t;
        calcPositionKinematics(model, kin, q, false);
        for (int i = 0; i < nm; ++i) {
            const Eigen::Vector3d p = calcMarkerLocation(model, kin, i);
            for (int a = 0; a < 3; ++a) m.xyz(f, 3 * i + a) = p[a] + (o.noiseStdDev > 0 ? noise(rng) : 0.0);
        }
    }
    return trial;
}

}  // namespace rtmsk
