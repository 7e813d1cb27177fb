#include "tools/analyze_states.hpp"

#include <cmath>
#include <limits>

#include "common/error.hpp"
#include "io/table_io.hpp"
#include "signal/natural_spline.hpp"
#include "tools/id_tool.hpp"

namespace rtmsk {

namespace {

// The frames of the analysis among `time`'s samples (indices).
std::vector<Eigen::Index> selectFrames(const Eigen::VectorXd& time, const AnalyzeToolSetup& setup) {
    const double start = std::max(setup.startTime, setup.initialTime), end = std::min(setup.endTime, setup.finalTime);
    constexpr double kSlack = 1e-9;
    Eigen::Index first = 0, last = -1;
    for (Eigen::Index i = 0; i < time.size(); ++i) {
        if (time[i] <= start + kSlack) first = i;
        if (time[i] <= end + kSlack) last = i;
    }
    std::vector<Eigen::Index> rows;
    for (Eigen::Index i = first; i <= last; ++i)
        if (i == first || i == last || i % setup.stepInterval == 0) rows.push_back(i);
    if (rows.empty() || time[last] < start - kSlack)
        throw Error(setup.setupFile + ": no sample of the motion between " + std::to_string(start) + " and " + std::to_string(end) + " s");
    return rows;
}

AnalyzeStates fromStatesFile(const Model& model, const AnalyzeToolSetup& setup) {
    const Table states = readTable(setup.statesFile);
    states.requireIncreasingTime();
    const std::vector<Eigen::Index> rows = selectFrames(states.time, setup);
    const int n = model.getNumCoordinates();
    AnalyzeStates out;
    const auto frames = static_cast<Eigen::Index>(rows.size());
    out.time.resize(frames);
    out.q.resize(frames, n);
    out.qd.resize(frames, n);
    out.qdd = Eigen::MatrixXd::Constant(frames, n, std::numeric_limits<double>::quiet_NaN());
    for (int c = 0; c < n; ++c) {
        const Coordinate& co = model.coordinates[static_cast<std::size_t>(c)];
        const int qc = states.requireColumn(co.name, setup.statesFile), uc = states.requireColumn(co.name + "_u", setup.statesFile);
        const double scale = states.inDegrees && co.motionType == MotionType::Rotational ? M_PI / 180 : 1.0;
        for (Eigen::Index r = 0; r < frames; ++r) {
            out.q(r, c) = scale * states.data(rows[static_cast<std::size_t>(r)], qc);
            out.qd(r, c) = scale * states.data(rows[static_cast<std::size_t>(r)], uc);
        }
    }
    for (Eigen::Index r = 0; r < frames; ++r) out.time[r] = states.time[rows[static_cast<std::size_t>(r)]];
    return out;
}

}  // namespace

AnalyzeStates prepareAnalyzeStates(const Model& model, const AnalyzeToolSetup& setup, std::vector<std::string>* warnings) {
    if (!setup.statesFile.empty()) return fromStatesFile(model, setup);
    if (!setup.speedsFile.empty())
        throw Error(setup.setupFile + ": a <speeds_file> is not supported yet; leave it empty (the speeds then come from the coordinates' spline)");
    const Table coordinates = readTable(setup.coordinatesFile);
    const CoordinateTrajectories traj = prepareCoordinates(model, coordinates, setup.cutoffHz, setup.coordinatesFile, warnings);
    // Unfiltered, the frames are the file's own rows (a repeated last row
    // included, as OpenSim records it); filtered, the padded storage's.
    const Eigen::VectorXd& frameTimes = setup.cutoffHz < 0 ? coordinates.time : traj.time;
    const std::vector<Eigen::Index> rows = selectFrames(frameTimes, setup);
    const auto ns = traj.time.size();
    const int nc = traj.spline->getNumColumns();
    Eigen::MatrixXd rates(ns, nc);
    for (Eigen::Index i = 0; i < ns; ++i)
        for (int c = 0; c < nc; ++c) rates(i, c) = traj.spline->calc(c, 1, traj.time[i]);
    const NaturalSpline rateSpline(5, traj.time, rates);
    const int n = model.getNumCoordinates();
    const auto frames = static_cast<Eigen::Index>(rows.size());
    AnalyzeStates out;
    out.time.resize(frames);
    out.q.resize(frames, n);
    out.qd.resize(frames, n);
    out.qdd.resize(frames, n);
    for (Eigen::Index r = 0; r < frames; ++r) {
        const double t = out.time[r] = frameTimes[rows[static_cast<std::size_t>(r)]];
        for (int c = 0; c < n; ++c) {
            const int col = traj.splineColumn[static_cast<std::size_t>(c)];
            out.q(r, c) = col < 0 ? model.coordinates[static_cast<std::size_t>(c)].defaultValue : traj.spline->calc(col, 0, t);
            out.qd(r, c) = col < 0 ? 0.0 : rateSpline.calc(col, 0, t);
            out.qdd(r, c) = col < 0 ? 0.0 : rateSpline.calc(col, 1, t);
        }
    }
    return out;
}

}  // namespace rtmsk
