#include "tools/id_tool.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>

#include "common/error.hpp"
#include "common/text.hpp"
#include "multibody/passive_force.hpp"
#include "signal/filters.hpp"
#include "algorithm/inverse_dynamics.hpp"
#include "parsers/setup/external_loads_setup.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk {

using tinyxml2::XMLElement;
namespace fs = std::filesystem;

void CoordinateTrajectories::calc(const Model& model, double t, Eigen::VectorXd& q, Eigen::VectorXd& qd, Eigen::VectorXd& qdd) const {
    for (int c = 0; c < model.getNumCoordinates(); ++c) {
        const int col = splineColumn[c];
        q[c] = col < 0 ? model.coordinates[c].defaultValue : spline->calc(col, 0, t);
        qd[c] = col < 0 ? 0.0 : spline->calc(col, 1, t);
        qdd[c] = col < 0 ? 0.0 : spline->calc(col, 2, t);
    }
}

CoordinateTrajectories prepareCoordinates(const Model& model, const Table& in, double cutoffHz, const std::string& file,
                                          std::vector<std::string>* warnings) {
    const int n = static_cast<int>(in.time.size());
    if (n < 4) throw makeError(file, 0, "needs at least 4 rows for inverse dynamics, has " + std::to_string(n));
    std::vector<int> used;  // table columns that feed model coordinates
    CoordinateTrajectories out;
    out.splineColumn.assign(model.getNumCoordinates(), -1);
    for (int c = 0; c < model.getNumCoordinates(); ++c) {
        const int col = in.findColumn(model.coordinates[c].name);
        if (col < 0) {
            if (warnings) warnings->push_back(file + " has no column for coordinate '" + model.coordinates[c].name + "'; its default value is used");
            continue;
        }
        out.splineColumn[c] = static_cast<int>(used.size());
        used.push_back(col);
    }
    // Values no joint can take (more than a few hundred turns, lengths of
    // kilometres) are a broken file, refused with their line: carried into
    // the splines they would make every frame NaN.
    for (std::size_t u = 0; u < used.size(); ++u) {
        const int c = out.splineColumn.empty() ? -1 : static_cast<int>(std::find(out.splineColumn.begin(), out.splineColumn.end(), static_cast<int>(u)) - out.splineColumn.begin());
        const Coordinate& coordinate = model.coordinates[static_cast<std::size_t>(c)];
        const bool translational = coordinate.motionType == MotionType::Translational;
        const double limit = translational ? 1e4 : in.inDegrees ? 1e5 : 2e3;
        for (int r = 0; r < n; ++r)
            if (const double v = in.data(r, used[u]); !(std::abs(v) <= limit))
                throw makeError(file, in.rowLines.empty() ? 0 : in.rowLines[static_cast<std::size_t>(r)],
                                "coordinate '" + coordinate.name + "' is " + text::formatShortest(v) + (translational ? " m" : in.inDegrees ? " deg" : " rad") +
                                    " at t = " + text::formatShortest(in.time[r]) + " s: no joint takes such a value (a broken file?)");
    }
    std::vector<double> time(in.time.data(), in.time.data() + n);
    std::vector<std::vector<double>> cols;
    for (int col : used) cols.emplace_back(in.data.col(col).data(), in.data.col(col).data() + n);
    // A repeated row (the same time and values, as some exported files end:
    // OpenSim's forward tool writes its last state at 2.99999999999998 and
    // again at 3) is dropped; a spline through two knots 1e-14 s apart rings
    // across the whole trial. The same time with other values is ambiguous
    // and refused.
    constexpr double kSameTime = 1e-9, kSameValue = 1e-9;
    for (std::size_t i = time.size() - 1; i > 0; --i) {
        if (!(time[i] - time[i - 1] < kSameTime)) continue;
        for (const auto& c : cols)
            if (!(std::abs(c[i] - c[i - 1]) <= kSameValue * (1 + std::abs(c[i]))))
                throw makeError(file, 0, "two rows at time " + std::to_string(time[i]) + " s with different values");
        time.erase(time.begin() + static_cast<std::ptrdiff_t>(i));
        for (auto& c : cols) c.erase(c.begin() + static_cast<std::ptrdiff_t>(i));
        if (warnings) warnings->push_back(file + ": a repeated row at time " + std::to_string(time[i - 1]) + " s is dropped");
    }
    if (cutoffHz >= 0) {
        const int pad = n / 2;
        time = padOddReflection(time, pad);
        for (auto& c : cols) c = padOddReflection(c, pad);
        double dtMin = 1e300;
        for (std::size_t i = 1; i < time.size(); ++i) dtMin = std::min(dtMin, time[i] - time[i - 1]);
        const double dtAvg = (time.back() - time.front()) / static_cast<double>(time.size() - 1);
        if (!(dtMin > 1e-12)) throw makeError(file, 0, "time stamps are not increasing; cannot filter");
        if (dtAvg - dtMin > 2.2e-16) {
            // Non-uniform steps (e.g. times rounded to 1 ms): resample at the smallest step.
            Eigen::VectorXd t = Eigen::Map<Eigen::VectorXd>(time.data(), static_cast<Eigen::Index>(time.size()));
            Eigen::MatrixXd y(t.size(), static_cast<Eigen::Index>(cols.size()));
            for (std::size_t k = 0; k < cols.size(); ++k) y.col(static_cast<Eigen::Index>(k)) = Eigen::Map<Eigen::VectorXd>(cols[k].data(), t.size());
            const NaturalSpline resampler(5, t, y);
            const int nr = static_cast<int>(std::floor((time.back() - time.front()) / dtMin + 1e-7)) + 1;
            std::vector<double> newTime(nr);
            for (int i = 0; i < nr; ++i) newTime[i] = time.front() + dtMin * i;
            for (std::size_t k = 0; k < cols.size(); ++k) {
                cols[k].resize(nr);
                for (int i = 0; i < nr; ++i) cols[k][i] = resampler.calc(static_cast<int>(k), 0, newTime[i]);
            }
            time = newTime;
        }
        for (auto& c : cols) c = butterworth3ZeroPhase(c, dtMin, cutoffHz);
    }
    const auto m = static_cast<Eigen::Index>(time.size());
    if (m < 4) throw makeError(file, 0, "needs at least 4 distinct rows for inverse dynamics, has " + std::to_string(m));
    out.time = Eigen::Map<Eigen::VectorXd>(time.data(), m);
    Eigen::MatrixXd y(m, static_cast<Eigen::Index>(cols.size()));
    for (std::size_t k = 0; k < cols.size(); ++k) y.col(static_cast<Eigen::Index>(k)) = Eigen::Map<Eigen::VectorXd>(cols[k].data(), m);
    for (int c = 0; c < model.getNumCoordinates(); ++c)
        if (out.splineColumn[c] >= 0 && in.inDegrees && model.coordinates[c].motionType == MotionType::Rotational)
            y.col(out.splineColumn[c]) *= M_PI / 180.0;
    out.spline = std::make_unique<NaturalSpline>(5, out.time, y);
    return out;
}

IdResult runInverseDynamicsTool(const Model& model, const Table& coordinates, const ExternalLoads* loads, double cutoffHz,
                                const std::optional<std::pair<double, double>>& timeRange, const std::string& file,
                                std::vector<std::string>* warnings, const std::vector<std::string>& forcesToExclude) {
    coordinates.requireIncreasingTime();
    const CoordinateTrajectories traj = prepareCoordinates(model, coordinates, cutoffHz, file, warnings);
    const Eigen::VectorXd& t = traj.time;
    const double first = t[0], last = t[t.size() - 1];
    // The data's own range: the filter's padding is the tool's business, not
    // a range the user asked for. Without a time range, that is what is solved;
    // a time range is clamped to the padded data, as OpenSim's tool clamps it.
    const double dataFirst = coordinates.time[0], dataLast = coordinates.time[coordinates.time.size() - 1];
    const double start = timeRange ? std::max(first, timeRange->first) : dataFirst;
    const double final = timeRange ? std::min(last, timeRange->second) : dataLast;
    if (timeRange && (timeRange->first > last || timeRange->second < first))
        throw makeError(file, 0, "time range [" + text::formatShortest(timeRange->first) + ", " + text::formatShortest(timeRange->second) +
                                     "] lies outside the coordinate data [" + text::formatShortest(dataFirst) + ", " + text::formatShortest(dataLast) + "]");
    // OpenSim's Storage::findIndex: the last sample at or before the time.
    auto findIndex = [&](double time) {
        int i = 0;
        while (i < t.size() && !(time < t[i])) ++i;
        return std::max(i - 1, 0);
    };
    const int i0 = findIndex(start), i1 = findIndex(final);
    if (loads && (t[i0] < loads->getFirstTime() - 1e-6 || t[i1] > loads->getLastTime() + 1e-6)) {
        const double overlapFirst = std::max(dataFirst, loads->getFirstTime()), overlapLast = std::min(dataLast, loads->getLastTime());
        const auto range = [](double a, double b) { return "[" + text::formatShortest(a) + ", " + text::formatShortest(b) + "] s"; };
        std::string why = "the coordinates cover " + range(dataFirst, dataLast) + " and the external loads " +
                          range(loads->getFirstTime(), loads->getLastTime()) + ", but inverse dynamics needs loads at every frame it solves";
        if (timeRange) why += " (" + range(timeRange->first, timeRange->second) + " asked)";
        why += overlapFirst < overlapLast ? ": give --time-range " + text::formatShortest(overlapFirst) + "," + text::formatShortest(overlapLast) +
                                                " (their overlap)"
                                          : ": they do not overlap at all (is it the right loads file?)";
        throw makeError(file, 0, why);
    }
    std::vector<const CoordinateLimitForce*> springs;
    bool excludeAll = false;
    for (const auto& name : forcesToExclude) {
        std::string upper = name;
        for (char& ch : upper) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
        excludeAll = excludeAll || upper == "ALL";
    }
    for (const auto& spring : model.limitForces)
        if (!excludeAll && std::find(forcesToExclude.begin(), forcesToExclude.end(), spring.name) == forcesToExclude.end()) springs.push_back(&spring);
    InverseDynamicsData solver(model);
    IdResult r;
    r.labels = getGeneralizedForceLabels(model);
    const int nt = i1 - i0 + 1, nq = model.getNumCoordinates();
    r.time = t.segment(i0, nt);
    r.tau.resize(nt, nq);
    r.jointLoads.resize(nt, kJointLoadValues * static_cast<Eigen::Index>(model.joints.size()));
    Eigen::Matrix<double, 1, Eigen::Dynamic> packed(1, r.jointLoads.cols());
    Eigen::VectorXd q(nq), qd(nq), qdd(nq), tau(nq);
    std::vector<AppliedLoad> applied;
    double seconds = 0;
    for (int k = 0; k < nt; ++k) {
        traj.calc(model, r.time[k], q, qd, qdd);
        if (loads) loads->calcLoads(r.time[k], applied);
        const auto t0 = std::chrono::steady_clock::now();
        tau = calcInverseDynamics(model, solver, q, qd, qdd, applied);
        for (const CoordinateLimitForce* spring : springs) tau[spring->coordinate] -= calcCoordinateLimitForce(*spring, q[spring->coordinate], qd[spring->coordinate]);
        seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (!tau.allFinite()) {
            int c = 0;
            while (c < nq && std::isfinite(tau[c])) ++c;
            throw makeError(file, 0, "inverse dynamics gave " + text::formatShortest(tau[c]) + " for '" + model.coordinates[static_cast<std::size_t>(c)].name +
                                         "' at t = " + text::formatShortest(r.time[k]) + " s, the first frame that is not finite: no output written " +
                                         "(its inputs there: the coordinates" + std::string(loads ? " and the external loads" : "") + ")");
        }
        r.tau.row(k) = tau.transpose();
        packJointLoads(solver.getJointLoads(), packed.data());
        r.jointLoads.row(k) = packed;
    }
    r.solveSeconds = seconds;
    return r;
}

std::vector<int> getOpenSimCoordinateOrder(const Model& model) {
    std::vector<int> depth(model.joints.size(), 0);
    for (int j : model.jointOrder) {  // parents before children
        const int parent = model.joints[static_cast<std::size_t>(j)].parentBody;
        depth[static_cast<std::size_t>(j)] = parent > 0 ? depth[static_cast<std::size_t>(model.bodies[static_cast<std::size_t>(parent)].joint)] + 1 : 1;
    }
    std::vector<int> joints(model.joints.size());
    for (std::size_t j = 0; j < joints.size(); ++j) joints[j] = static_cast<int>(j);
    std::stable_sort(joints.begin(), joints.end(), [&](int a, int b) { return depth[static_cast<std::size_t>(a)] < depth[static_cast<std::size_t>(b)]; });
    std::vector<int> order;
    for (int j : joints)
        for (int c : model.joints[static_cast<std::size_t>(j)].coordinates) order.push_back(c);
    return order;
}

Table makeGeneralizedForcesTable(const Model& model, const IdResult& r) {
    Table t;
    t.title = "Inverse Dynamics Generalized Forces";
    t.time = r.time;
    const std::vector<int> order = getOpenSimCoordinateOrder(model);
    t.data.resize(r.tau.rows(), static_cast<Eigen::Index>(order.size()));
    for (std::size_t k = 0; k < order.size(); ++k) {
        t.labels.push_back(r.labels[static_cast<std::size_t>(order[k])]);
        t.data.col(static_cast<Eigen::Index>(k)) = r.tau.col(order[k]);
    }
    return t;
}

Table makeJointLoadsTable(const Model& model, const IdResult& r, const JointLoadScale& scale) {
    Table t;
    t.title = "Joint Loads";
    t.header["units"] = scale.description;
    t.labels = getJointLoadLabels(model);
    t.time = r.time;
    t.data = r.jointLoads;
    const std::vector<double> columnScale = getJointLoadColumnScales(scale, model.joints.size());
    for (Eigen::Index c = 0; c < t.data.cols(); ++c) t.data.col(c) *= columnScale[static_cast<std::size_t>(c)];
    return t;
}

IdToolRun runIdTool(const IdSetup& setup, const IdToolOptions& options) {
    IdToolRun run;
    run.model = loadToolModel(setup.setupFile, setup.modelFile, "", &run.warnings);
    const Model& model = run.model;
    run.inputs = {setup.setupFile, model.sourceFile, setup.coordinatesFile};
    if (setup.coordinatesFile.empty()) throw makeError(setup.setupFile, 0, "names no <coordinates_file>; give --coordinates");
    Table coordinates = readTable(setup.coordinatesFile);
    if (!coordinates.header.count("inDegrees") && setup.coordinatesInDegrees) coordinates.inDegrees = *setup.coordinatesInDegrees;
    std::unique_ptr<ExternalLoads> loads;
    if (options.c3d) {
        const C3dInput in = readC3dInput(*options.c3d, &model);
        run.inputs.push_back(options.c3d->file);
        run.notes = describeFootAssignments(in);
        if (!in.trial.plates.empty()) {
            loads = std::make_unique<ExternalLoads>(&model, makeC3dExternalLoads(in), in.grf);
            run.loadsDescription = std::to_string(loads->getNumLoads()) + " plate(s) of " + options.c3d->file;
        }
    } else if (!setup.externalLoadsFile.empty()) {
        const ExternalLoadsSpec spec = readExternalLoads(setup.externalLoadsFile);
        loads = std::make_unique<ExternalLoads>(&model, spec, readTable(spec.dataFile));
        run.inputs.push_back(setup.externalLoadsFile);
        run.inputs.push_back(spec.dataFile);
        run.loadsDescription = std::to_string(loads->getNumLoads()) + " from " + spec.dataFile;
    }
    run.jointLoadScale = makeJointLoadScale(model, options.normalize, options.heightM);
    run.result = runInverseDynamicsTool(model, coordinates, loads.get(), setup.cutoffHz, setup.timeRange, setup.coordinatesFile, &run.warnings,
                                        setup.forcesToExclude);
    // Frames rtmsk ik marked as guessed poses (too few markers): their moments are said to be theirs, never passed on in silence.
    if (const int valid = coordinates.findColumn(kIkValidColumn); valid >= 0 && run.result.time.size() > 0) {
        const double first = run.result.time[0], last = run.result.time[run.result.time.size() - 1];
        std::string times;
        int guessed = 0;
        for (Eigen::Index r = 0; r < coordinates.time.size(); ++r)
            if (coordinates.data(r, valid) == 0 && coordinates.time[r] >= first - 1e-9 && coordinates.time[r] <= last + 1e-9)
                if (++guessed <= 5) times += (guessed > 1 ? " " : "") + text::formatShortest(coordinates.time[r]);
        if (guessed > 0) {
            run.guessedFrames = guessed;
            run.warnings.push_back(setup.coordinatesFile + " marks " + std::to_string(guessed) + " of its frames in the solved range as guessed poses (" +
                                   kIkValidColumn + " = 0: too few markers for IK; t = " + times + (guessed > 5 ? " ..." : "") +
                                   "): their moments are computed from those guesses");
        }
    }
    return run;
}

std::vector<std::string> writeIdOutputs(const IdToolRun& run, const IdSetup& setup) {
    if (setup.outputFile.empty()) throw makeError(setup.setupFile, 0, "no output file: give --out or <output_gen_force_file> in the setup");
    const fs::path out(setup.outputFile);
    const std::vector<std::string> outputs = {setup.outputFile, (out.parent_path() / (out.stem().string() + "_joint_loads.sto")).string()};
    refuseOutputsOverInputs(outputs, run.inputs);
    Table forces = makeGeneralizedForcesTable(run.model, run.result);
    if (run.guessedFrames > 0) forces.header["rtmsk_guessed_frames"] = std::to_string(run.guessedFrames) + " (frames whose IK pose was guessed)";
    writeToolTable(outputs[0], forces);
    writeToolTable(outputs[1], makeJointLoadsTable(run.model, run.result, run.jointLoadScale));
    return outputs;
}

}  // namespace rtmsk
