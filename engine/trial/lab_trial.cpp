#include "trial/lab_trial.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "common/error.hpp"
#include "rtmsk/driver_lab.hpp"

namespace rtmsk {

Eigen::Matrix3d parseLabAxes(const std::string& axes, const std::string& what) {
    if (axes.empty()) return Eigen::Matrix3d::Identity();
    try {
        return plugins::parseAxes(axes);
    } catch (const std::invalid_argument& e) {
        throw Error(what + ": " + e.what());
    }
}

MarkerTrajectories makeMarkerTrajectories(const C3dTrial& trial, const Eigen::Matrix3d& labToModel) {
    MarkerTrajectories m;
    m.sourceFile = trial.sourceFile;
    m.names = trial.markerNames;
    m.dataRate = trial.pointRate;
    m.units = "m";
    const int frames = trial.getNumFrames(), count = static_cast<int>(trial.markerNames.size());
    const double toMetres = trial.getPointUnitsToMetres();
    m.time.resize(frames);
    m.xyz.resize(frames, 3 * count);
    for (int f = 0; f < frames; ++f) {
        m.time[f] = trial.getFrameTime(f);
        for (int k = 0; k < count; ++k)
            m.xyz.row(f).segment<3>(3 * k) = (labToModel * (trial.markers.row(f).segment<3>(3 * k).transpose() * toMetres)).transpose();
    }
    return m;
}

std::string getPlateColumnPrefix(int plate) { return std::to_string(plate + 1) + "_ground_"; }

Table makeGroundReactionTable(const C3dTrial& trial, const Eigen::Matrix3d& labToModel, double minLoadN) {
    Table t;
    t.title = "GroundReactionForces";
    for (std::size_t p = 0; p < trial.plates.size(); ++p) {
        const std::string n = getPlateColumnPrefix(static_cast<int>(p));
        for (const char* q : {"force_v", "force_p", "torque_"})
            for (const char* a : {"x", "y", "z"}) t.labels.push_back(n + q + a);
    }
    const int samples = trial.getNumAnalogSamples();
    const double toMetres = trial.getPointUnitsToMetres();
    t.time.resize(samples);
    t.data.resize(samples, static_cast<Eigen::Index>(t.labels.size()));
    double load[9];
    for (int s = 0; s < samples; ++s) {
        t.time[s] = trial.getAnalogTime(s);
        for (std::size_t p = 0; p < trial.plates.size(); ++p) {
            const C3dForcePlate& plate = trial.plates[p];
            const C3dPlateSample w = calcPlateSample(plate, trial.analog.row(s));
            const plugins::PlateMeasurement m{w.force, w.momentAtCenter * toMetres, plate.center * toMetres, plate.plateToLab.col(2)};
            plugins::calcPlateLoad(m, labToModel, minLoadN, load);
            for (int v = 0; v < 9; ++v) t.data(s, static_cast<Eigen::Index>(9 * p) + v) = load[v];
        }
    }
    return t;
}

std::vector<GroundLoadTrack> findGroundLoadTracks(const ExternalLoadsSpec& spec, const Table& data) {
    std::vector<GroundLoadTrack> tracks;
    for (const ExternalForceSpec& f : spec.forces) {
        if (f.forceIdentifier.empty() || f.pointIdentifier.empty() || f.forceExpressedInBody != "ground" || f.pointExpressedInBody != "ground")
            continue;
        GroundLoadTrack t;
        t.name = f.name;
        t.time = data.time;
        t.force.resize(data.time.size(), 3);
        t.point.resize(data.time.size(), 3);
        const char* axes[3] = {"x", "y", "z"};
        for (int a = 0; a < 3; ++a) {
            t.force.col(a) = data.data.col(data.requireColumn(f.forceIdentifier + axes[a], spec.dataFile));
            t.point.col(a) = data.data.col(data.requireColumn(f.pointIdentifier + axes[a], spec.dataFile));
        }
        tracks.push_back(std::move(t));
    }
    return tracks;
}

namespace {
// The sample of `time` nearest t (time increasing).
Eigen::Index findNearestSample(const Eigen::VectorXd& time, double t) {
    const double* begin = time.data();
    const double* at = std::lower_bound(begin, begin + time.size(), t);
    Eigen::Index k = at - begin;
    if (k >= time.size()) return time.size() - 1;
    if (k > 0 && t - time[k - 1] < time[k] - t) --k;
    return k;
}
}  // namespace

std::vector<Foot> findFeet(const Model& model) {
    std::vector<Foot> feet;
    for (std::size_t b = 1; b < model.bodies.size(); ++b)
        if (model.bodies[b].name.rfind("calcn", 0) == 0) feet.push_back({static_cast<int>(b), {static_cast<int>(b)}});
    // A body belongs to the foot it hangs from: walk up from each body.
    for (std::size_t b = 1; b < model.bodies.size(); ++b)
        for (int a = model.joints[static_cast<std::size_t>(model.bodies[b].joint)].parentBody; a > 0;
             a = model.joints[static_cast<std::size_t>(model.bodies[static_cast<std::size_t>(a)].joint)].parentBody)
            for (Foot& f : feet)
                if (f.body == a) f.bodies.push_back(static_cast<int>(b));
    return feet;
}

std::vector<FootAssignment> assignLoadsToFeet(const Model& model, const MarkerTrajectories& markers,
                                              const std::vector<GroundLoadTrack>& loads, double minLoadN) {
    // Per foot: the trial's columns of the markers it carries.
    std::vector<int> feet;
    std::vector<std::vector<int>> footMarkers;
    for (const Foot& foot : findFeet(model)) {
        std::vector<int> columns;
        for (const Marker& mk : model.markers)
            if (std::find(foot.bodies.begin(), foot.bodies.end(), mk.body) != foot.bodies.end())
                if (const int column = markers.findMarker(mk.name); column >= 0) columns.push_back(column);
        if (columns.empty()) continue;
        feet.push_back(foot.body);
        footMarkers.push_back(columns);
    }
    if (feet.size() < 2)
        throw Error("model " + model.sourceFile + ": cannot tell which foot a plate is under: it needs two feet (bodies named calcn*) " +
                    "with markers that " + markers.sourceFile + " has, and found " + std::to_string(feet.size()) +
                    "; name the bodies instead");
    const Eigen::Vector3d up = -model.gravity.normalized();
    std::vector<FootAssignment> out;
    for (const GroundLoadTrack& load : loads) {
        std::vector<double> sum(feet.size(), 0.0);
        std::vector<int> count(feet.size(), 0);
        FootAssignment a;
        for (int f = 0; f < markers.getNumFrames(); ++f) {
            const Eigen::Index s = findNearestSample(load.time, markers.time[f]);
            if (std::abs(load.time[s] - markers.time[f]) > 0.05 || load.force.row(s).dot(up) <= minLoadN) continue;
            ++a.contactFrames;
            const Eigen::Vector3d point = load.point.row(s).transpose();
            for (std::size_t k = 0; k < feet.size(); ++k) {
                double nearest = std::numeric_limits<double>::infinity();
                for (int column : footMarkers[k]) {
                    const Eigen::Vector3d d = markers.xyz.row(f).segment<3>(3 * column).transpose() - point;
                    if (d.allFinite()) nearest = std::min(nearest, (d - d.dot(up) * up).norm());
                }
                if (std::isfinite(nearest)) sum[k] += nearest, ++count[k];
            }
        }
        std::vector<std::pair<double, std::size_t>> ranked;
        for (std::size_t k = 0; k < feet.size(); ++k)
            if (count[k] > 0) ranked.emplace_back(sum[k] / count[k], k);
        std::sort(ranked.begin(), ranked.end());
        if (a.contactFrames > 0 && !ranked.empty()) {
            a.body = model.bodies[static_cast<std::size_t>(feet[ranked[0].second])].name;
            a.meanDistance = ranked[0].first;
            a.runnerUpDistance = ranked.size() > 1 ? ranked[1].first : std::numeric_limits<double>::infinity();
        }
        out.push_back(a);
    }
    return out;
}

ExternalLoadsSpec makePlateExternalLoads(const std::vector<std::string>& bodies, const std::string& dataFile) {
    ExternalLoadsSpec spec;
    spec.dataFile = dataFile;
    for (std::size_t p = 0; p < bodies.size(); ++p) {
        if (bodies[p].empty()) continue;
        ExternalForceSpec f;
        const std::string n = getPlateColumnPrefix(static_cast<int>(p));
        f.name = "plate" + std::to_string(p + 1);
        f.appliedToBody = bodies[p];
        f.forceIdentifier = n + "force_v";
        f.pointIdentifier = n + "force_p";
        f.torqueIdentifier = n + "torque_";
        spec.forces.push_back(f);
    }
    return spec;
}

}  // namespace rtmsk
