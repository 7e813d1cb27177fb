#include "tools/delay_analysis.hpp"

#include "parsers/setup/external_loads_setup.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "algorithm/inverse_dynamics.hpp"
#include "common/error.hpp"
#include "common/svg_figure.hpp"
#include "common/text.hpp"
#include "signal/filters.hpp"
#include "tools/id_tool.hpp"

namespace rtmsk {

namespace {

struct Segment {
    int first = 0, last = 0;  // frames, inclusive
};

// Linear interpolation of column c of (time, values) at t; NaN outside.
double interpolate(const Eigen::VectorXd& time, const Eigen::MatrixXd& values, Eigen::Index c, double t) {
    if (t < time[0] || t > time[time.size() - 1]) return NAN;
    const Eigen::Index k = std::upper_bound(time.data(), time.data() + time.size(), t) - time.data();
    if (k >= time.size()) return values(time.size() - 1, c);
    const double a = (t - time[k - 1]) / (time[k] - time[k - 1]);
    return (1 - a) * values(k - 1, c) + a * values(k, c);
}

// Gait cycles from the loads' vertical force at each frame (frames x loads).
std::vector<Segment> findCycles(const Eigen::VectorXd& time, const Eigen::MatrixXd& vertical, double contactN, double startup) {
    std::vector<Segment> cycles;
    for (Eigen::Index l = 0; l < vertical.cols(); ++l) {
        std::vector<int> onsets, offsets;
        for (Eigen::Index f = 1; f < vertical.rows(); ++f) {
            if (vertical(f - 1, l) <= contactN && vertical(f, l) > contactN) onsets.push_back(static_cast<int>(f));
            if (vertical(f - 1, l) > contactN && vertical(f, l) <= contactN) offsets.push_back(static_cast<int>(f));
        }
        if (onsets.size() >= 2) {
            for (std::size_t k = 0; k + 1 < onsets.size(); ++k) cycles.push_back({onsets[k], onsets[k + 1] - 1});
        } else if (onsets.size() == 1) {  // touched once: its contact
            const auto end = std::find_if(offsets.begin(), offsets.end(), [&](int o) { return o > onsets[0]; });
            cycles.push_back({onsets[0], end == offsets.end() ? static_cast<int>(vertical.rows()) - 1 : *end});
        }
    }
    cycles.erase(std::remove_if(cycles.begin(), cycles.end(),
                                [&](const Segment& s) { return time[s.first] < time[0] + startup || s.last - s.first < 4; }),
                 cycles.end());
    return cycles;
}

}  // namespace

DelayAnalysis analyzeFilterDelay(const Model& model, const IkTrialResult& ik, const ExternalLoads& loads, const DelayAnalysisOptions& o) {
    const int n = ik.getNumFrames(), nq = model.getNumCoordinates();
    if (n < 20) throw Error("the delay analysis needs a trial of at least 20 frames, this one has " + std::to_string(n));
    DelayAnalysis a;
    const double dt = (ik.time[n - 1] - ik.time[0]) / (n - 1);
    a.frameRateHz = 1 / dt;

    // Offline: OpenSim's ID chain on the IK motion.
    const IdResult offline = runInverseDynamicsTool(model, makeCoordinatesTable(model, ik.time, ik.q), &loads, o.referenceCutoffHz,
                                                    std::make_pair(ik.time[0], ik.time[n - 1]), "IK");
    // The moments compared: rotational coordinates of every joint but the root's.
    std::vector<int> compared;
    for (int c = 0; c < nq; ++c) {
        const Coordinate& coord = model.coordinates[static_cast<std::size_t>(c)];
        bool root = false;
        for (const Joint& j : model.joints)
            if (j.parentBody == 0 && std::find(j.coordinates.begin(), j.coordinates.end(), c) != j.coordinates.end()) root = true;
        if (!root && coord.motionType == MotionType::Rotational && !coord.locked) compared.push_back(c), a.coordinates.push_back(coord.name);
    }
    // The offline moments and the raw loads at each IK frame.
    Eigen::MatrixXd ref(n, static_cast<Eigen::Index>(compared.size()));
    std::vector<std::vector<AppliedLoad>> raw(static_cast<std::size_t>(n));
    Eigen::MatrixXd vertical(n, loads.getNumLoads());
    const Eigen::Vector3d up = -model.gravity.normalized();
    for (int f = 0; f < n; ++f) {
        for (std::size_t k = 0; k < compared.size(); ++k) ref(f, static_cast<Eigen::Index>(k)) = interpolate(offline.time, offline.tau, compared[k], ik.time[f]);
        loads.calcLoads(ik.time[f], raw[static_cast<std::size_t>(f)]);
        for (int l = 0; l < loads.getNumLoads(); ++l) {
            const AppliedLoad& load = raw[static_cast<std::size_t>(f)][static_cast<std::size_t>(l)];
            if (load.forceFrame != 0 || load.pointFrame != 0) throw Error("the delay analysis needs ground loads expressed in ground");
            vertical(f, l) = load.force.dot(up);
        }
    }
    const std::vector<Segment> cycles = findCycles(ik.time, vertical, o.contactN, o.startupSeconds);
    a.cycles = static_cast<int>(cycles.size());
    if (cycles.empty()) throw Error("no gait cycle: no ground load rises through " + std::to_string(o.contactN) + " N after the first " +
                                    std::to_string(o.startupSeconds) + " s");

    InverseDynamicsData id(model);
    const int nl = loads.getNumLoads();
    const int maxLag = static_cast<int>(std::ceil(0.25 / dt));
    for (double fc = o.firstHz; fc <= o.lastHz + 1e-9; fc += o.stepHz) {
        if (fc > a.frameRateHz / 4) break;  // the discrete filter no longer behaves as the continuous one
        RealtimeLowpass qf(nq, fc), lf(6 * nl, fc);
        Eigen::VectorXd q(nq), w(6 * nl);
        Eigen::MatrixXd rt(n, static_cast<Eigen::Index>(compared.size()));
        std::vector<AppliedLoad> applied(static_cast<std::size_t>(nl));
        for (int f = 0; f < n; ++f) {
            q = ik.q.row(f).transpose();
            for (int l = 0; l < nl; ++l) {
                const AppliedLoad& load = raw[static_cast<std::size_t>(f)][static_cast<std::size_t>(l)];
                w.segment<3>(6 * l) = load.force;
                w.segment<3>(6 * l + 3) = (load.hasPoint ? load.point : Eigen::Vector3d::Zero()).cross(load.force) + load.torque;
            }
            if (f == 0) qf.reset(q), lf.reset(w);
            else qf.update(ik.time[f] - ik.time[f - 1], q), lf.update(ik.time[f] - ik.time[f - 1], w);
            for (int l = 0; l < nl; ++l)
                applied[static_cast<std::size_t>(l)] = makePlateLoad(raw[static_cast<std::size_t>(f)][static_cast<std::size_t>(l)].body, Eigen::Vector3d::Zero(),
                                                                     lf.getValue().segment<3>(6 * l), lf.getValue().segment<3>(6 * l + 3));
            const Eigen::VectorXd& tau = calcInverseDynamics(model, id, qf.getValue(), qf.getRate(), qf.getAcceleration(), applied);
            for (std::size_t k = 0; k < compared.size(); ++k) rt(f, static_cast<Eigen::Index>(k)) = tau[compared[k]];
        }
        // Cross-correlation over the cycles: the lag at which real-time best matches offline.
        std::vector<double> corr(static_cast<std::size_t>(maxLag + 1), 0.0);
        for (int lag = 0; lag <= maxLag; ++lag)
            for (Eigen::Index k = 0; k < rt.cols(); ++k) {
                double sxy = 0, sxx = 0, syy = 0, sx = 0, sy = 0;
                int m = 0;
                for (const Segment& s : cycles)
                    for (int f = s.first; f <= s.last && f + lag < n; ++f) {
                        const double x = ref(f, k), y = rt(f + lag, k);
                        if (!std::isfinite(x)) continue;
                        sx += x, sy += y, sxx += x * x, syy += y * y, sxy += x * y, ++m;
                    }
                const double vx = sxx - sx * sx / m, vy = syy - sy * sy / m;
                if (m > 2 && vx > 0 && vy > 0) corr[static_cast<std::size_t>(lag)] += (sxy - sx * sy / m) / std::sqrt(vx * vy) / rt.cols();
            }
        const int best = static_cast<int>(std::max_element(corr.begin(), corr.end()) - corr.begin());
        double refine = 0;
        if (best > 0 && best < maxLag) {
            const double c0 = corr[static_cast<std::size_t>(best - 1)], c1 = corr[static_cast<std::size_t>(best)], c2 = corr[static_cast<std::size_t>(best + 1)];
            const double denom = c0 - 2 * c1 + c2;
            if (denom < 0) refine = 0.5 * (c0 - c2) / denom;
        }
        DelayPoint p;
        p.cutoffHz = fc;
        p.delaySeconds = (best + refine) * dt;
        p.analyticDelaySeconds = std::sqrt(2.0) / (2 * M_PI * fc);
        double rmse = 0, aligned = 0;
        int terms = 0;
        p.rmsePerCoordinate.assign(static_cast<std::size_t>(rt.cols()), 0.0);
        p.alignedRmsePerCoordinate.assign(static_cast<std::size_t>(rt.cols()), 0.0);
        std::vector<int> cyclesPerCoordinate(static_cast<std::size_t>(rt.cols()), 0);
        for (const Segment& s : cycles)
            for (Eigen::Index k = 0; k < rt.cols(); ++k) {
                double e = 0, ea = 0;
                int m = 0;
                for (int f = s.first; f <= s.last; ++f) {
                    const double shifted = interpolate(ik.time, rt, k, ik.time[f] + p.delaySeconds);
                    if (!std::isfinite(ref(f, k)) || !std::isfinite(shifted)) continue;
                    e += std::pow(rt(f, k) - ref(f, k), 2);
                    ea += std::pow(shifted - ref(f, k), 2);
                    ++m;
                }
                if (m == 0) continue;
                rmse += std::sqrt(e / m), aligned += std::sqrt(ea / m), ++terms;
                const auto kk = static_cast<std::size_t>(k);
                p.rmsePerCoordinate[kk] += std::sqrt(e / m), p.alignedRmsePerCoordinate[kk] += std::sqrt(ea / m), ++cyclesPerCoordinate[kk];
            }
        p.rmse = rmse / terms;
        p.alignedRmse = aligned / terms;
        for (std::size_t k = 0; k < cyclesPerCoordinate.size(); ++k) {
            const double cycleCount = cyclesPerCoordinate[k] > 0 ? cyclesPerCoordinate[k] : NAN;
            p.rmsePerCoordinate[k] /= cycleCount, p.alignedRmsePerCoordinate[k] /= cycleCount;
        }
        a.points.push_back(p);
    }
    return a;
}

const DelayPoint* DelayAnalysis::findLowerBound() const {
    const auto it = std::min_element(points.begin(), points.end(), [](const DelayPoint& x, const DelayPoint& y) { return x.alignedRmse < y.alignedRmse; });
    return it == points.end() ? nullptr : &*it;
}
const DelayPoint* DelayAnalysis::findUpperBound() const {
    const auto it = std::min_element(points.begin(), points.end(), [](const DelayPoint& x, const DelayPoint& y) { return x.rmse < y.rmse; });
    return it == points.end() ? nullptr : &*it;
}

std::string makeDelaySummary(const DelayAnalysis& a, const std::string& trialName) {
    std::ostringstream s;
    char line[256];
    s << "delay analysis of " << trialName << ": " << a.cycles << " gait cycle(s), " << a.coordinates.size()
      << " joint moments, frames at " << a.frameRateHz << " Hz\n";
    const DelayPoint *lower = a.findLowerBound(), *upper = a.findUpperBound();
    if (!lower || !upper) return s.str() + "no cut-off could be evaluated\n";
    std::snprintf(line, sizeof line, "  lower bound %4.0f Hz: time-aligned RMSE %.2f N m (least), delay %.1f ms\n", lower->cutoffHz,
                  lower->alignedRmse, 1e3 * lower->delaySeconds);
    s << line;
    std::snprintf(line, sizeof line, "  upper bound %4.0f Hz: RMSE %.2f N m (least), time-aligned RMSE %.2f N m, delay %.1f ms\n", upper->cutoffHz,
                  upper->rmse, upper->alignedRmse, 1e3 * upper->delaySeconds);
    s << line;
    s << "  feedback wants the least delay that keeps the shape: choose between the bounds, nearer the upper one the\n"
         "  faster the feedback must be (the delay falls as 1/fc; the analytic column is the filter's own group delay)\n";
    std::snprintf(line, sizeof line, "  per DOF (N m, mean over cycles)   %10s %10s   %10s %10s\n", "RMSE", "aligned", "RMSE", "aligned");
    s << line;
    std::snprintf(line, sizeof line, "  %-32s %21s   %21s\n", "", ("at " + text::formatSignificant(lower->cutoffHz, 3) + " Hz").c_str(),
                  ("at " + text::formatSignificant(upper->cutoffHz, 3) + " Hz").c_str());
    s << line;
    for (std::size_t k = 0; k < a.coordinates.size(); ++k) {
        std::snprintf(line, sizeof line, "  %-32s %10.2f %10.2f   %10.2f %10.2f\n", a.coordinates[k].c_str(), lower->rmsePerCoordinate[k],
                      lower->alignedRmsePerCoordinate[k], upper->rmsePerCoordinate[k], upper->alignedRmsePerCoordinate[k]);
        s << line;
    }
    return s.str();
}

void writeDelayAnalysis(const DelayAnalysis& a, const std::string& dir, const std::string& trialName) {
    namespace fs = std::filesystem;
    fs::create_directories(dir);
    std::ofstream csv(fs::path(dir) / "delay_analysis.csv");
    csv << "cutoff_hz,delay_ms,analytic_group_delay_ms,rmse_nm,time_aligned_rmse_nm\n";
    for (const DelayPoint& p : a.points)
        csv << p.cutoffHz << "," << 1e3 * p.delaySeconds << "," << 1e3 * p.analyticDelaySeconds << "," << p.rmse << "," << p.alignedRmse << "\n";
    std::ofstream perDof(fs::path(dir) / "delay_analysis_per_dof.csv");
    perDof << "cutoff_hz,coordinate,rmse_nm,time_aligned_rmse_nm\n";
    for (const DelayPoint& p : a.points)
        for (std::size_t k = 0; k < a.coordinates.size(); ++k)
            perDof << p.cutoffHz << "," << a.coordinates[k] << "," << p.rmsePerCoordinate[k] << "," << p.alignedRmsePerCoordinate[k] << "\n";
    std::ofstream(fs::path(dir) / "delay_analysis.txt") << makeDelaySummary(a, trialName);
    // One SVG: both RMSE curves (left axis, N m) and the delay (right axis, ms)
    // against the cut-off, with the two bounds of the choice marked.
    SvgFigure svg(760, 440, 70, 70, 60, 46);
    double maxE = 0, maxD = 0, maxF = 1;
    for (const DelayPoint& p : a.points) maxE = std::max({maxE, p.rmse, p.alignedRmse}), maxD = std::max(maxD, 1e3 * p.delaySeconds), maxF = std::max(maxF, p.cutoffHz);
    maxE = maxE > 0 ? maxE : 1, maxD = maxD > 0 ? maxD : 1;
    const double x0 = svg.getPlotLeft(), x1 = svg.getPlotRight(), y0 = svg.getPlotTop() + 32, y1 = svg.getPlotBottom();
    const auto X = [&](double f) { return x0 + (f / maxF) * (x1 - x0); };
    const auto polyline = [&](auto value, double top, const char* colour) {
        std::ostringstream s;
        s << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"2\" points=\"";
        for (const DelayPoint& p : a.points) s << X(p.cutoffHz) << "," << y0 + (1 - value(p) / top) * (y1 - y0) << " ";
        s << "\"/>\n";
        return s.str();
    };
    svg.addTitleLine(0, trialName + ": what the real-time filter's cut-off costs in joint moments");
    svg.addRaw("<text x=\"" + std::to_string(x0) + "\" y=\"34\"><tspan fill=\"#d62728\">RMSE vs offline (N m)</tspan>"
               "<tspan dx=\"16\" fill=\"#2ca02c\">time-aligned RMSE (N m)</tspan><tspan dx=\"16\" fill=\"#1f77b4\">delay (ms, right axis)</tspan></text>\n");
    for (int k = 0; k <= 4; ++k) {
        const double y = y0 + k * (y1 - y0) / 4;
        svg.addLine(x0, y, x1, y, "#dddddd");
        svg.addText(x0 - 6, y + 4, text::formatSignificant(maxE * (1 - k / 4.0), 3), "black", "end");
        svg.addText(x1 + 6, y + 4, text::formatSignificant(maxD * (1 - k / 4.0), 3));
    }
    const double step = maxF > 40 ? 10 : 5;
    for (double f = 0; f <= maxF + 1e-9; f += step) svg.addText(X(f), y1 + 16, text::formatSignificant(f, 3), "black", "middle");
    svg.addRaw(polyline([](const DelayPoint& p) { return p.rmse; }, maxE, "#d62728") +
               polyline([](const DelayPoint& p) { return p.alignedRmse; }, maxE, "#2ca02c") +
               polyline([](const DelayPoint& p) { return 1e3 * p.delaySeconds; }, maxD, "#1f77b4"));
    // The bounds (doc/analyze.md): the least time-aligned RMSE (the shape kept best) and the least RMSE.
    if (const DelayPoint* lower = a.findLowerBound())
        svg.addMarker(X(lower->cutoffHz), "#2ca02c", "lower bound " + text::formatSignificant(lower->cutoffHz, 3) + " Hz", true);
    if (const DelayPoint* upper = a.findUpperBound())
        svg.addMarker(X(upper->cutoffHz), "#d62728", "upper bound " + text::formatSignificant(upper->cutoffHz, 3) + " Hz", true);
    svg.addAxisTitles("real-time low-pass cut-off (Hz)", "joint-moment RMSE (N m)", "delay (ms)");
    std::ofstream(fs::path(dir) / "delay_analysis.svg") << svg.finish();
}

DelayToolRun runDelayTool(const IkSetup& setup, const DelayToolOptions& options) {
    DelayToolRun run;
    run.model = loadToolModel(setup.setupFile, setup.modelFile, "", &run.warnings);
    const Model& model = run.model;
    run.inputs = {setup.setupFile, model.sourceFile};
    MarkerTrajectories markers;
    std::unique_ptr<ExternalLoads> loads;
    if (options.c3d) {
        const C3dInput in = readC3dInput(*options.c3d, &model);
        run.notes = describeFootAssignments(in);
        if (in.trial.plates.empty()) throw Error(options.c3d->file + " has no force plates: the analysis compares joint moments");
        markers = in.markers;
        loads = std::make_unique<ExternalLoads>(&model, makeC3dExternalLoads(in), in.grf);
        run.inputs.push_back(options.c3d->file);
    } else {
        if (setup.markerFile.empty()) throw Error("give the markers: --setup, --trc or --c3d");
        if (options.externalLoadsFile.empty()) throw Error("give --external-loads <xml> (or --c3d): the analysis compares joint moments");
        markers = readTrc(setup.markerFile);
        const ExternalLoadsSpec spec = readExternalLoads(options.externalLoadsFile);
        loads = std::make_unique<ExternalLoads>(&model, spec, readTable(spec.dataFile));
        run.inputs.insert(run.inputs.end(), {setup.markerFile, options.externalLoadsFile, spec.dataFile});
    }
    run.trialName = std::filesystem::path(markers.sourceFile).stem().string();
    IkTrialOptions ik;
    ik.settings.accuracy = setup.accuracy;
    ik.settings.constraintWeight = setup.constraintWeight;
    ik.tasks = setup.tasks;
    ik.timeRange = setup.timeRange;
    run.ik = runIkTrial(model, markers, ik, options.progress, &run.warnings);
    run.analysis = analyzeFilterDelay(model, run.ik, *loads, options.analysis);
    return run;
}

std::vector<std::string> writeDelayOutputs(const DelayToolRun& run, const std::string& dir) {
    namespace fs = std::filesystem;
    const fs::path d = dir.empty() ? fs::path(run.trialName + "_delay") : fs::path(dir);
    std::vector<std::string> outputs;
    for (const char* f : {"delay_analysis.csv", "delay_analysis_per_dof.csv", "delay_analysis.txt", "delay_analysis.svg"}) outputs.push_back((d / f).string());
    refuseOutputsOverInputs(outputs, run.inputs);
    writeDelayAnalysis(run.analysis, d.string(), run.trialName);
    return outputs;
}

}  // namespace rtmsk
