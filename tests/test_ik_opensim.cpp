// Marker IK against OpenSim. Case A (T1) must match OpenSim's CI reference and
// OpenSim 4.6; cases J and L (real markers) must reach an optimum at least as
// good as OpenSim 4.6's on every frame; H and I are legacy references whose
// differences are reported, not asserted (see MANIFEST).
#include <gtest/gtest.h>

#include <cstdio>

#include "cases.hpp"
#include "tools/ik_tool.hpp"
#include "multibody/kinematics.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "test_support.hpp"

using namespace rtmsk;
using namespace rtmsk::test;

namespace {

struct Solved {
    Model model;
    IkSetup setup;
    MarkerTrajectories trc;
    IkTrialOptions options;
    IkTrialResult result;
};

Solved solveSetup(const std::string& setupFile, const std::string& modelOverride = {}) {
    Solved s{Model{}, readIkSetup(data(setupFile)), {}, {}, {}};
    if (!modelOverride.empty()) s.setup.modelFile = data(modelOverride);
    s.model = loadOsimModel(s.setup.modelFile);
    s.trc = readTrc(s.setup.markerFile);
    s.options.settings.accuracy = s.setup.accuracy;
    s.options.settings.constraintWeight = s.setup.constraintWeight;
    s.options.timeRange = s.setup.timeRange;
    s.options.tasks = s.setup.tasks;
    s.result = runIkTrial(s.model, s.trc, s.options);
    return s;
}

struct CoordinateDiff {
    std::string name;
    bool translation;
    double rms, max;  // deg or mm
};

// Per-coordinate RMS difference from a reference .mot, matched by time.
std::vector<CoordinateDiff> compareToReference(const Solved& s, const std::string& refFile) {
    const Table ref = readTable(refFile);
    std::vector<CoordinateDiff> out;
    for (int c = 0; c < s.model.getNumCoordinates(); ++c) {
        const int col = ref.findColumn(s.model.coordinates[c].name);
        if (col < 0) continue;
        const bool tr = isTranslation(s.model, c);
        double sum = 0, mx = 0;
        int n = 0;
        for (int f = 0; f < s.result.getNumFrames(); ++f) {
            const int r = nearestRow(ref.time, s.result.time[f]);
            if (r < 0) continue;
            const Eigen::VectorXd qRef = qFromRow(s.model, ref, r);
            double d = s.result.q(f, c) - qRef[c];
            d *= tr ? 1e3 : (s.model.coordinates[c].motionType == MotionType::Rotational ? 180.0 / M_PI : 1.0);
            sum += d * d;
            mx = std::max(mx, std::abs(d));
            ++n;
        }
        out.push_back({s.model.coordinates[c].name, tr, n ? std::sqrt(sum / n) : NAN, mx});
    }
    return out;
}

void printTable(const char* title, const std::vector<CoordinateDiff>& diffs) {
    std::printf("\n%s\n  %-22s %12s %12s\n", title, "coordinate", "RMS", "max");
    for (const auto& d : diffs)
        std::printf("  %-22s %9.4f %-3s %9.4f %-3s\n", d.name.c_str(), d.rms, d.translation ? "mm" : "deg", d.max,
                    d.translation ? "mm" : "deg");
}

// The IK objective (as OpenSim's Assembler defines it) for given marker
// locations and q: 1/2 sum w|p-x|^2 / sum w + 1/2 sum w_c (q_c - target)^2.
double objective(const Solved& s, const IkTaskBinding& bind, int frameRow, const Eigen::MatrixXd& locations, int locRow,
                 const Eigen::VectorXd& q, double* markerPart) {
    double sw = 0, sum = 0;
    for (std::size_t i = 0; i < bind.markerTasks.size(); ++i) {
        const Eigen::Vector3d x = s.trc.xyz.block<1, 3>(frameRow, 3 * bind.sourceMarker[i]).transpose();
        if (!x.allFinite()) continue;
        const Eigen::Vector3d p = locations.block<1, 3>(locRow, 3 * static_cast<Eigen::Index>(i)).transpose();
        sum += bind.markerTasks[i].weight * (p - x).squaredNorm();
        sw += bind.markerTasks[i].weight;
    }
    *markerPart = sum;
    double value = 0.5 * sum / sw;
    for (std::size_t j = 0; j < bind.coordinateTasks.size(); ++j) {
        const auto& t = bind.coordinateTasks[j];
        const double target = s.model.coordinates[t.coordinate].defaultValue;  // J uses default_value tasks
        value += 0.5 * t.weight * std::pow(q[t.coordinate] - target, 2);
    }
    return value;
}

// Our optimum against OpenSim 4.6's on every frame, using OpenSim's own
// reported marker locations for its side.
void checkOptimumNoWorseThanOpenSim(const Solved& s, const Case& c) {
    const IkTaskBinding bind = bindIkTrial(s.model, s.trc, s.options);
    for (const auto& spec : bind.coordinateTaskSpecs) ASSERT_EQ(spec.valueType, IkTaskSpec::ValueType::DefaultValue);
    const Table osimQ = readTable(data(c.opensim46Ik));
    const Table osimLoc = readTable(data(c.opensim46Markers));
    // OpenSim's marker columns, reordered to our marker tasks.
    Eigen::MatrixXd osimLocations(osimLoc.time.size(), 3 * bind.markerTasks.size());
    for (std::size_t i = 0; i < bind.markerTasks.size(); ++i) {
        const std::string name = s.model.markers[bind.markerTasks[i].marker].name;
        const int col = osimLoc.findColumn(name + "_tx");
        ASSERT_GE(col, 0) << "OpenSim did not report marker " << name << ": the task sets differ";
        osimLocations.middleCols(3 * static_cast<Eigen::Index>(i), 3) = osimLoc.data.middleCols(col, 3);
    }
    ASSERT_EQ(static_cast<std::size_t>(osimLoc.labels.size()), 3 * bind.markerTasks.size()) << "OpenSim used a different marker set";
    double sumOurs = 0, sumTheirs = 0, worstRel = -1e300, sumMarkersOurs = 0, sumMarkersTheirs = 0;
    int frames = 0, worse = 0;
    for (int f = 0; f < s.result.getNumFrames(); ++f) {
        const int trcRow = nearestRow(s.trc.time, s.result.time[f]);
        const int locRow = nearestRow(osimLoc.time, s.result.time[f]);
        const int qRow = nearestRow(osimQ.time, s.result.time[f]);
        ASSERT_TRUE(trcRow >= 0 && locRow >= 0 && qRow >= 0) << "t=" << s.result.time[f];
        double mOurs, mTheirs;
        const double ours = objective(s, bind, trcRow, s.result.markerLocations, f, s.result.q.row(f).transpose(), &mOurs);
        const double theirs = objective(s, bind, trcRow, osimLocations, locRow, qFromRow(s.model, osimQ, qRow), &mTheirs);
        const double rel = (ours - theirs) / theirs;
        worstRel = std::max(worstRel, rel);
        worse += rel > 1e-4;
        EXPECT_LE(rel, 1e-4) << "case " << c.letter << " t=" << s.result.time[f] << ": our objective " << ours
                             << " is worse than OpenSim's " << theirs;
        sumOurs += ours;
        sumTheirs += theirs;
        sumMarkersOurs += mOurs;
        sumMarkersTheirs += mTheirs;
        ++frames;
    }
    std::printf("\ncase %s, %d frames: IK objective summed over the trial: rtmsk %.9g, OpenSim 4.6 %.9g (ratio %.6f);\n"
                "  worst frame relative to OpenSim %+.2e; weighted squared marker error (sum w e^2) summed: rtmsk %.6g, OpenSim %.6g\n",
                c.letter, frames, sumOurs, sumTheirs, sumOurs / sumTheirs, worstRel, sumMarkersOurs, sumMarkersTheirs);
    EXPECT_EQ(worse, 0);
    EXPECT_LE(sumOurs, sumTheirs) << "summed over the trial our optimum is worse than OpenSim's";
}

}  // namespace

TEST(IkCaseA, SetupRunsUnmodifiedAndMatchesOpenSim) {
    const Solved s = solveSetup(kCaseA.setup);
    EXPECT_EQ(s.result.getNumFrames(), 73);
    EXPECT_EQ(s.result.countUnconverged(), 0);
    const auto vsStd = compareToReference(s, data("opensim-core/Applications/IK/tests/resources/std_subject01_walk1_ik.mot"));
    const auto vs46 = compareToReference(s, data(kCaseA.opensim46Ik));
    printTable("case A vs std_subject01_walk1_ik.mot (OpenSim CI reference)", vsStd);
    printTable("case A vs OpenSim 4.6", vs46);
    ASSERT_EQ(vsStd.size(), 23u);
    ASSERT_EQ(vs46.size(), 23u);
    for (const auto& d : vsStd) EXPECT_LT(d.rms, 0.1) << d.name;
    for (const auto& d : vs46) EXPECT_LT(d.rms, 0.05) << d.name;
}

TEST(IkCaseJ, OptimumNoWorseThanOpenSim46) {
    const Solved s = solveSetup(kCaseJ.setup, kCaseJ.model);
    EXPECT_EQ(s.result.getNumFrames(), 121);
    EXPECT_EQ(s.result.countUnconverged(), 0);
    printTable("case J vs OpenSim 4.6 (per-coordinate difference)", compareToReference(s, data(kCaseJ.opensim46Ik)));
    checkOptimumNoWorseThanOpenSim(s, kCaseJ);
}

TEST(IkCaseL, CouplersExactAndOptimumNoWorseThanOpenSim46) {
    const Solved s = solveSetup(kCaseL.setup, kCaseL.model);
    EXPECT_EQ(s.result.countUnconverged(), 0);
    ASSERT_EQ(s.model.couplers.size(), 2u);
    double worstCoupler = 0;
    for (int f = 0; f < s.result.getNumFrames(); ++f)
        for (const auto& cc : s.model.couplers)
            worstCoupler = std::max(worstCoupler, std::abs(s.result.q(f, cc.dependent) - cc.function.calcValue(s.result.q(f, cc.independent))));
    std::printf("\ncase L: %d frames, worst coupler violation %.3e\n", s.result.getNumFrames(), worstCoupler);
    EXPECT_LT(worstCoupler, 1e-8);
    printTable("case L vs OpenSim 4.6 (per-coordinate difference)", compareToReference(s, data(kCaseL.opensim46Ik)));
    checkOptimumNoWorseThanOpenSim(s, kCaseL);
}

// Legacy references: they load and solve; differences are reported only.
TEST(IkLegacyCases, HAndILoadSolveAndReport) {
    const Solved h = solveSetup("opensim-models/Pipelines/Gait10dof18musc/OutputReference/IK/walk_Setup_IK.xml");
    EXPECT_EQ(h.result.countUnconverged(), 0);
    printTable("case H vs legacy subject01_walk_IK.mot (T2, report only)",
               compareToReference(h, data("opensim-models/Pipelines/Gait10dof18musc/OutputReference/IK/subject01_walk_IK.mot")));
    const Solved i = solveSetup("opensim-models/Pipelines/Gait2354_Simbody/subject01_Setup_IK.xml",
                                "opensim-models/Pipelines/Gait2354_Simbody/OutputReference/subject01_simbody.osim");
    EXPECT_EQ(i.result.countUnconverged(), 0);
    printTable("case I vs legacy OutputReference/subject01_walk1_ik.mot (T2, report only)",
               compareToReference(i, data("opensim-models/Pipelines/Gait2354_Simbody/OutputReference/subject01_walk1_ik.mot")));
}

// The extrapolated start (IkSettings::extrapolateStart) changes where each
// frame starts, not where it ends: on cases J and L, every frame solved both
// ways in the same run, the objectives agree and the start saves iterations.
TEST(IkWarmStart, ExtrapolatedStartReachesTheSameOptimumInFewerIterations) {
    for (const Case* c : {&kCaseJ, &kCaseL}) {
        Solved s{Model{}, readIkSetup(data(c->setup)), {}, {}, {}};
        s.model = loadOsimModel(data(c->model));
        s.trc = readTrc(s.setup.markerFile);
        s.options.tasks = s.setup.tasks;
        const IkTaskBinding bind = bindIkTrial(s.model, s.trc, s.options);
        const std::vector<int> frames = selectFrames(s.trc.time, s.setup.timeRange, s.trc.sourceFile);
        IkSettings settings;
        settings.accuracy = s.setup.accuracy;
        settings.constraintWeight = s.setup.constraintWeight;
        std::vector<double> objective[2];
        long iterations[2] = {0, 0};
        for (int extrapolate = 0; extrapolate < 2; ++extrapolate) {
            settings.extrapolateStart = extrapolate == 1;
            const IkProblem problem(s.model, bind.markerTasks, bind.coordinateTasks, settings);
            IkWorkspace ws(problem);
            Eigen::Matrix3Xd obs(3, static_cast<Eigen::Index>(bind.markerTasks.size()));
            Eigen::VectorXd targets = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(bind.coordinateTasks.size()));
            for (std::size_t j = 0; j < bind.coordinateTasks.size(); ++j)
                targets[static_cast<Eigen::Index>(j)] = s.model.coordinates[bind.coordinateTasks[j].coordinate].defaultValue;
            for (int row : frames) {
                for (std::size_t i = 0; i < bind.markerTasks.size(); ++i)
                    obs.col(static_cast<Eigen::Index>(i)) = s.trc.xyz.block<1, 3>(row, 3 * bind.sourceMarker[i]).transpose();
                ws.setFrameTime(s.trc.time[row]);
                const IkFrameResult& r = solveIkFrame(problem, ws, obs, targets);
                EXPECT_TRUE(r.converged) << c->letter << " row " << row;
                objective[extrapolate].push_back(r.objective);
                iterations[extrapolate] += r.iterations;
            }
        }
        double worst = 0, worstBetter = 0;
        for (std::size_t f = 1; f < frames.size(); ++f) {  // the first frame is the same cold start either way
            const double relative = (objective[1][f] - objective[0][f]) / objective[0][f];
            worst = std::max(worst, relative);
            worstBetter = std::min(worstBetter, relative);
        }
        const double n = static_cast<double>(frames.size());
        std::printf("case %s, %zu frames: iterations per frame %.2f -> %.2f with the extrapolated start; objective relative to the plain "
                    "warm start from %+.1e to %+.1e\n",
                    c->letter, frames.size(), iterations[0] / n, iterations[1] / n, worstBetter, worst);
        // Both stop at a last step under the accuracy (1e-5 rad or m, 1e-4 for L): their optima agree to what that leaves.
        EXPECT_LT(worst, 1e-7) << c->letter;
        EXPECT_LT(iterations[1], iterations[0]) << c->letter;
    }
}
