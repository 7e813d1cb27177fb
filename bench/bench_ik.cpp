// IK benchmark: per-frame solve time of rtmsk's solver against Simbody's
// Assembler with a Markers goal (the solver inside OpenSim's IK tool), on the
// same frames at the same accuracy, measured in the same run.
//   bench_ik [--frames 10000] [--assembler-frames 1000] [--pin CPU]
//            [--objectives-out FILE] [--objectives-check FILE] [--hessian newton|gauss-newton]
//            [--only TEXT]
// Each case also solves every frame with Gauss-Newton's Hessian (the solver
// before Newton's), in turn with the timed solver frame by frame (the order
// alternating), and prints its row and the ratio: a baseline from the same
// run, which this shared machine's drift cannot tilt. --hessian gauss-newton
// times Gauss-Newton in both rows (the ratio then reads about 1: the check
// that the comparison is fair).
// --objectives-out writes every timed frame's objective; --objectives-check
// reads such a file (from another build, the same frames) and reports the
// worst relative excess of this build's objective over it, failing (exit 2)
// beyond 1e-9: a faster solver must reach the same optimum.
// --only runs the cases whose label contains TEXT ("gait2392 (case J) 31",
// "Rajagopal couplers (case L) 41", ...), for a profiler.
// Subsets of 14 or 32 markers leave some coordinates unobservable, so the
// two solvers may settle on different angles there; all-marker rows compare the same optimum.
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "tools/ik_tool.hpp"
#include "trial/marker_clusters.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "reference/simbody_system.hpp"
#include "assembler_tracking.hpp"
#include "bench_support.hpp"
#include "machine_info.hpp"

using namespace rtmsk;
using Clock = std::chrono::steady_clock;

namespace {

struct Trial {
    const char* name;
    const char* setup;
    const char* model;
};

// Per-frame objectives by case ("gait2392 (case J) 31"), for --objectives-out/-check.
using Objectives = std::map<std::string, std::vector<double>>;

Objectives readObjectives(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error("cannot read objectives file " + path);
    Objectives all;
    std::string line;
    for (int number = 1; std::getline(in, line); ++number) {
        const auto tab = line.rfind('\t');
        char* end = nullptr;
        const double value = tab == std::string::npos ? 0 : std::strtod(line.c_str() + tab + 1, &end);
        if (tab == std::string::npos || end == line.c_str() + tab + 1 || *end != '\0')
            throw std::runtime_error(path + ":" + std::to_string(number) + ": not \"case<TAB>objective\": " + line);
        all[line.substr(0, tab)].push_back(value);
    }
    return all;
}

// The objective a build may exceed another's by, relative, and still be at the same optimum.
constexpr double kObjectiveTolerance = 1e-9;

bool gNewton = true;  // --hessian
std::string gOnly;    // --only

bool runCase(const Trial& trial, int markerLimit, int frames, int assemblerFrames, std::ofstream* objectivesOut,
             const Objectives* reference) {
    const std::string dir = rtmsk::bench::findDataDir();
    IkSetup setup = readIkSetup(dir + "/" + trial.setup);
    const Model model = loadOsimModel(dir + "/" + trial.model);
    const MarkerTrajectories trc = readTrc(setup.markerFile);
    IkTrialOptions options;
    options.tasks = setup.tasks;
    options.timeRange = setup.timeRange;
    IkTaskBinding bind = bindIkTrial(model, trc, options);
    if (markerLimit < static_cast<int>(bind.markerTasks.size())) {
        bind.markerTasks.resize(markerLimit);
        bind.sourceMarker.resize(markerLimit);
    }
    const int nm = static_cast<int>(bind.markerTasks.size());
    const std::string key = std::string(trial.name) + " " + std::to_string(nm);
    if (key.find(gOnly) == std::string::npos) return true;
    IkSettings settings;
    settings.accuracy = setup.accuracy;
    settings.constraintWeight = setup.constraintWeight;
    settings.newtonHessian = gNewton;
    const IkProblem problem(model, bind.markerTasks, bind.coordinateTasks, settings);
    IkWorkspace ws(problem);
    // The baseline in the same run, frame by frame in turn (which first alternates): Gauss-Newton's Hessian.
    IkSettings gaussNewtonSettings = settings;
    gaussNewtonSettings.newtonHessian = false;
    const IkProblem gaussNewton(model, bind.markerTasks, bind.coordinateTasks, gaussNewtonSettings);
    IkWorkspace gaussNewtonWs(gaussNewton);
    const std::vector<int> rows = selectFrames(trc.time, setup.timeRange, trc.sourceFile);
    Eigen::VectorXd targets(static_cast<Eigen::Index>(bind.coordinateTasks.size()));
    for (std::size_t j = 0; j < bind.coordinateTasks.size(); ++j)
        targets[j] = model.coordinates[bind.coordinateTasks[j].coordinate].defaultValue;
    Eigen::Matrix3Xd obs(3, nm);
    // Frames run forwards then backwards through the trial (ping-pong), so
    // 10,000 frames never jump from the last frame back to the first.
    auto load = [&](int f) {
        const int n = static_cast<int>(rows.size()), period = std::max(1, 2 * (n - 1));
        const int m = f % period;
        const int row = rows[static_cast<std::size_t>(m < n ? m : period - m)];
        for (int i = 0; i < nm; ++i) obs.col(i) = trc.xyz.block<1, 3>(row, 3 * bind.sourceMarker[i]).transpose();
    };

    // rtmsk: the first frame assembles from the default pose and is not timed.
    load(0);
    solveIkFrame(problem, ws, obs, targets);
    solveIkFrame(gaussNewton, gaussNewtonWs, obs, targets);
    std::vector<double> ours, theirs;
    long gaussNewtonIterations = 0;
    const auto solveGaussNewton = [&] {
        const auto t0 = Clock::now();
        gaussNewtonIterations += solveIkFrame(gaussNewton, gaussNewtonWs, obs, targets).iterations;
        theirs.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    };
    std::vector<Eigen::VectorXd> oursQ;
    std::vector<double> objectives;
    int unconverged = 0;
    long iterations = 0;
    for (int f = 1; f <= frames; ++f) {
        load(f);
        if (f % 2) solveGaussNewton();
        const auto t0 = Clock::now();
        const IkFrameResult& r = solveIkFrame(problem, ws, obs, targets);
        ours.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
        if (!(f % 2)) solveGaussNewton();
        unconverged += !r.converged;
        iterations += r.iterations;
        objectives.push_back(r.objective);
        if (f <= assemblerFrames) oursQ.push_back(r.q);
    }

    // Simbody Assembler with the same goals, as OpenSim's InverseKinematicsSolver sets it up.
    SimbodySystem sys(model);
    SimTK::State state = sys.updDefaultState();
    SimTK::Assembler assembler(sys.updSystem());
    assembler.setAccuracy(setup.accuracy);
    assembler.setSystemConstraintsWeight(setup.constraintWeight);
    auto* markers = new SimTK::Markers();
    SimTK::Array_<SimTK::String> names;
    for (const auto& t : bind.markerTasks) {
        const Marker& m = model.markers[t.marker];
        const Eigen::Vector3d& p = m.location;
        markers->addMarker(m.name, sys.getMobilizedBodyIndex(m.body), SimTK::Vec3(p.x(), p.y(), p.z()), t.weight);
        names.push_back(m.name);
    }
    assembler.adoptAssemblyGoal(markers);
    markers->defineObservationOrder(names);
    for (std::size_t j = 0; j < bind.coordinateTasks.size(); ++j) {
        const int c = bind.coordinateTasks[j].coordinate;
        assembler.adoptAssemblyGoal(new SimTK::QValue(sys.getCoordinateMobilizer(c), sys.getCoordinateQIndex(c), targets[j]),
                                    bind.coordinateTasks[j].weight);
    }
    sys.restrictAssembler(assembler);
    assembler.initialize(state);
    SimTK::Array_<SimTK::Vec3> observations(static_cast<unsigned>(nm));
    auto loadAssembler = [&](int f) {
        load(f);
        for (int i = 0; i < nm; ++i) observations[i] = SimTK::Vec3(obs(0, i), obs(1, i), obs(2, i));
        markers->moveAllObservations(observations);
    };
    const bench::AssemblerRun baseline = bench::trackAssembler(assembler, sys, state, model, assemblerFrames, oursQ, loadAssembler);
    const bench::Stats a = bench::summarize(ours), b = bench::summarize(baseline.microseconds), g = bench::summarize(theirs);
    std::printf(
        "%-28s %3d markers | rtmsk   %6d frames  median %8.1f us  p99 %8.1f us  %9.0f frames/s  %.2f iterations/frame  (%d not "
        "converged)\n",
        trial.name, nm, a.n, a.median, a.p99, 1e6 / a.mean, static_cast<double>(iterations) / frames, unconverged);
    std::printf(
        "%-28s %3d markers | G-N     %6d frames  median %8.1f us  p99 %8.1f us  %9.0f frames/s  %.2f iterations/frame  ratio median %.3f "
        "p99 %.3f mean %.3f\n",
        trial.name, nm, g.n, g.median, g.p99, 1e6 / g.mean, static_cast<double>(gaussNewtonIterations) / frames, a.median / g.median,
        a.p99 / g.p99, a.mean / g.mean);
    if (objectivesOut)
        for (double f : objectives) *objectivesOut << key << '\t' << std::setprecision(17) << f << '\n';
    bool same = true;
    if (reference) {
        const auto it = reference->find(key);
        if (it == reference->end() || it->second.size() != objectives.size()) {
            std::printf("%-28s %3d markers | objectives: the reference has no %d frames of this case\n", trial.name, nm, frames);
            same = false;
        } else {
            double worst = -1e300, best = 1e300;
            int worstFrame = 0;
            for (std::size_t f = 0; f < objectives.size(); ++f) {
                double excess = (objectives[f] - it->second[f]) / std::abs(it->second[f]);
                if (!std::isfinite(excess)) excess = std::numeric_limits<double>::infinity();  // a NaN objective is no optimum
                if (excess > worst) worst = excess, worstFrame = static_cast<int>(f) + 1;
                best = std::min(best, excess);
            }
            same = worst <= kObjectiveTolerance;
            std::printf("%-28s %3d markers | objective vs reference: worst excess %.2e (frame %d), best %.2e relative: %s\n", trial.name,
                        nm, worst, worstFrame, best, same ? "same optimum" : "WORSE than the reference");
        }
    }
    std::printf("%-28s %3d markers | Assembler %4d frames  median %8.1f us  p99 %8.1f us  %9.0f frames/s\n", trial.name, nm, b.n, b.median,
                b.p99, 1e6 / b.mean);
    std::printf("%-28s %3d markers | speed-up (median) %.1fx, (mean) %.1fx; max |q_rtmsk - q_Assembler| %.3f deg\n\n", trial.name, nm,
                b.median / a.median, b.mean / a.mean, baseline.maxDifferenceDeg);
    std::fflush(stdout);
    return same;
}

}  // namespace

// Gap filling per frame (algorithm/gap_fill.hpp), as acquisition runs it
// before IK: gait2392's walk with OpenSimRT's seven markers hidden from 1.1 s
// for 0.7 s, every marker of the trial, the frames played forwards and
// backwards; frames with and without gaps timed apart (the latter learn the
// reference shapes), beside the IK solve of the same markers.
void runGapFill(int frames) {
    const std::string d = bench::findDataDir() + "/opensim-models/Pipelines/Gait2392_Simbody/";
    const Model model = loadOsimModel(d + "OutputReference/subject01_simbody.osim");
    MarkerTrajectories trc = readTrc(d + "subject01_walk1.trc");
    std::vector<char> gap(static_cast<std::size_t>(trc.getNumFrames()), 0);
    for (const char* n : {"R.ASIS", "R.Thigh.Rear", "L.Thigh.Rear", "R.Shank.Upper", "L.Shank.Upper", "R.Toe.Tip", "L.Toe.Tip"})
        for (int f = 0; f < trc.getNumFrames(); ++f)
            if (trc.time[f] >= 1.1 && trc.time[f] < 1.8) trc.xyz.block<1, 3>(f, 3 * trc.findMarker(n)).setConstant(NAN), gap[static_cast<std::size_t>(f)] = 1;
    const GapFillProblem problem = makeGapFillProblem(bindMarkerClusters(model, trc.names), static_cast<int>(trc.names.size()), GapFillSettings{});
    GapFillData data(problem);
    Eigen::Matrix3Xd frame(3, static_cast<Eigen::Index>(trc.names.size()));
    std::vector<double> withGaps, without;
    double t = 0;
    for (int k = 0; k < frames; ++k) {
        const int period = 2 * trc.getNumFrames() - 2, i = k % period, f = i < trc.getNumFrames() ? i : period - i;
        for (Eigen::Index m = 0; m < frame.cols(); ++m) frame.col(m) = trc.xyz.block<1, 3>(f, 3 * m).transpose();
        t += 1.0 / trc.dataRate;
        const auto start = std::chrono::steady_clock::now();
        fillMarkerGaps(problem, data, t, frame, nullptr);
        const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
        (gap[static_cast<std::size_t>(f)] ? withGaps : without).push_back(us);
    }
    const bench::Stats g = bench::summarize(withGaps), c = bench::summarize(without);
    std::printf("gap filling, gait2392's walk, %zu markers in %zu clusters, 7 hidden from 1.1 s for 0.7 s (OpenSimRT's scenario), %d frames\n",
                trc.names.size(), problem.getClusters().size(), frames);
    std::printf("  frames with gaps     median %6.2f us  p99 %6.2f us  (%zu frames; %llu marker-frames filled)\n", g.median, g.p99, withGaps.size(),
                (unsigned long long)data.getCounts().filled);
    std::printf("  frames without gaps  median %6.2f us  p99 %6.2f us  (the reference shapes learnt)\n", c.median, c.p99);
}

int main(int argc, char** argv) {
    return bench::runBenchmark(
        argc, argv, "marker IK, gait2392 (case J) and Rajagopal (case L) with 14, 32 and all markers, against Simbody's Assembler",
        {{"--frames", "10000", "frames timed per case"},
         {"--assembler-frames", "1000", "frames the Assembler solves, the same ones (at most --frames)"},
         bench::kPinOption,
         {"--only", "", "run only the cases whose name contains this"},
         {"--hessian", "newton", "newton or gauss-newton: the timed solver's steps"},
         {"--objectives-out", "", "write every frame's objective here (a build's record)"},
         {"--objectives-check", "", "compare every frame's objective with a record; exit 2 beyond 1e-9 relative"}},
        [&](const bench::CommandLine& args) {
            const int frames = args.getInt("--frames"), assemblerFrames = std::min(args.getInt("--assembler-frames"), frames);
            const std::string objectivesOut = args.getText("--objectives-out"), objectivesCheck = args.getText("--objectives-check");
            gOnly = args.getText("--only");
            gNewton = args.getChoice("--hessian", {"newton", "gauss-newton"}) == "newton";
            std::printf("one core, warm-started tracking, timing excludes the first (assembled) frame\n\n");
            const Trial gait2392{"gait2392 (case J)", "opensim-models/Pipelines/Gait2392_Simbody/subject01_Setup_IK.xml",
                                 "opensim-models/Pipelines/Gait2392_Simbody/OutputReference/subject01_simbody.osim"};
            const Trial rajagopal{"Rajagopal couplers (case L)", "opensim-models_c71a184/Pipelines/Rajagopal/Setup_IK.xml",
                                  "opensim-models_c71a184/Pipelines/Rajagopal/outputReference/subject01_registered.osim"};
            bool same = true;
            std::ofstream out;
            if (!objectivesOut.empty()) {
                out.open(objectivesOut);
                if (!out) throw std::runtime_error("cannot write " + objectivesOut);
            }
            const Objectives reference = objectivesCheck.empty() ? Objectives{} : readObjectives(objectivesCheck);
            std::ofstream* o = objectivesOut.empty() ? nullptr : &out;
            const Objectives* r = objectivesCheck.empty() ? nullptr : &reference;
            for (int n : {14, 1000}) same = runCase(gait2392, n, frames, assemblerFrames, o, r) && same;  // 1000: all 31 markers
            for (int n : {14, 32, 1000}) same = runCase(rajagopal, n, frames, std::max(1, assemblerFrames / 5), o, r) && same;
            if (gOnly.empty() || std::string("gap filling").find(gOnly) != std::string::npos) runGapFill(frames);
            return same ? 0 : 2;
        });
}
