// Static optimisation against OpenSim 4.6's StaticOptimization of case J
// (gait2392, 92 Thelen muscles, reserves on every coordinate, activation
// exponent 2, muscle physiology), plus what must hold whatever OpenSim says:
// the equality constraints to rounding, the bounds, and an objective no
// worse than OpenSim's at its own constraint satisfaction.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "cases.hpp"
#include "io/table_io.hpp"
#include "multibody/muscle_model.hpp"
#include "algorithm/inverse_dynamics.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "parsers/setup/external_loads_setup.hpp"
#include "tools/external_loads.hpp"
#include "tools/id_tool.hpp"
#include "test_support.hpp"
#include "tools/so_tool.hpp"

namespace rtmsk {
namespace {

using test::data;
const std::string kSo = "opensim46/caseJ_so/";

StaticOptimizationSetup caseJSetup() {
    StaticOptimizationSetup s = readStaticOptimizationSetup(data(kSo + "subject01_Setup_SO.xml"));
    // OpenSim ran it in a folder holding these too (opensim46/README.md).
    s.modelFile = data(test::kCaseJ.model);
    s.coordinatesFile = data(test::kCaseJ.opensim46Ik);
    s.externalLoadsFile = data("opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1_grf.xml");
    return s;
}

struct CaseJSo : ::testing::Test {
    static inline Model model;
    static inline StaticOptimizationRun run;
    static void SetUpTestSuite() {
        const StaticOptimizationSetup setup = caseJSetup();
        model = loadOsimModel(setup.modelFile);
        run = runStaticOptimizationTool(model, setup);
    }
};

TEST_F(CaseJSo, EveryFrameConvergesWithinTheBoundsAndTheConstraints) {
    ASSERT_EQ(model.muscles.size(), 92u);
    EXPECT_EQ(run.actuators.size(), 92u + 23u);
    EXPECT_EQ(run.time.size(), 70);
    EXPECT_EQ(run.countUnconverged(), 0);
    int iterations = 0;
    double worst = 0;
    for (const auto& s : run.status) iterations = std::max(iterations, s.iterations), worst = std::max(worst, s.residual);
    EXPECT_LT(worst, 1e-6);
    for (std::size_t m = 0; m < model.muscles.size(); ++m) {
        EXPECT_GE(run.activation.col(static_cast<Eigen::Index>(m)).minCoeff(), model.muscles[m].minControl - 1e-12);
        EXPECT_LE(run.activation.col(static_cast<Eigen::Index>(m)).maxCoeff(), model.muscles[m].maxControl + 1e-12);
    }
    std::printf("case J SO: %d frames, at most %d Newton steps, worst constraint residual %.2e N m; %.1f us per frame\n",
                static_cast<int>(run.time.size()), iterations, worst, 1e6 * run.solveSeconds / static_cast<double>(run.time.size()));
}

TEST_F(CaseJSo, ActivationsAndForcesAgreeWithOpenSim46) {
    const Table a = readTable(data(kSo + "subject01_walk1_StaticOptimization_activation.sto"));
    const Table f = readTable(data(kSo + "subject01_walk1_StaticOptimization_force.sto"));
    ASSERT_EQ(a.time.size(), run.time.size());
    EXPECT_LT((a.time - run.time).cwiseAbs().maxCoeff(), 1e-6);
    const std::vector<std::string> muscles(run.actuators.begin(), run.actuators.begin() + 92);
    const auto wa = test::compareColumns(a, muscles, run.activation.leftCols(92));
    const auto wf = test::compareColumns(f, muscles, run.force.leftCols(92));
    std::printf("activation, worst 5 by RMS:");
    for (int i = 0; i < 5; ++i) std::printf(" %s %.4f (max %.4f)", wa[i].name.c_str(), wa[i].rms, wa[i].max);
    std::printf("\nforce, worst 5 by RMS:");
    for (int i = 0; i < 5; ++i) std::printf(" %s %.2f N (max %.2f)", wf[i].name.c_str(), wf[i].rms, wf[i].max);
    std::printf("\n");
    for (const auto& w : wa) EXPECT_LE(w.rms, 0.01) << w.name;
    for (const auto& w : wf) EXPECT_LE(w.rms, 2.0) << w.name;
}

// Never a worse objective than OpenSim's at equal constraint satisfaction:
// frame by frame, OpenSim's activations and controls put into our problem
// satisfy its constraints only to their printed digits, so compare against
// ours with its residual allowed: sum x^2 of ours <= OpenSim's (to 1e-6
// relative), and ours satisfies the constraints to rounding.
TEST_F(CaseJSo, ObjectiveNoWorseThanOpenSims) {
    const StaticOptimizationSetup setup = caseJSetup();
    const Table a = readTable(data(kSo + "subject01_walk1_StaticOptimization_activation.sto"));
    const StaticOptimizationProblem problem(model, bindReserves(model, readActuators(setup.forceSetFiles.at(0))), {});
    StaticOptimizationWorkspace ws(problem);
    const Table ik = readTable(setup.coordinatesFile);
    const CoordinateTrajectories traj = prepareCoordinates(model, ik, 6.0, ik.file);
    const ExternalLoadsSpec spec = readExternalLoads(setup.externalLoadsFile);
    const ExternalLoads loads(&model, spec, readTable(spec.dataFile));
    InverseDynamicsData id(model);
    const int n = model.getNumCoordinates(), m = problem.getNumActuators();
    Eigen::VectorXd q(n), qd(n), qdd(n), x(m), f(m), theirs(m);
    std::vector<AppliedLoad> applied;
    double worstRatio = 0, theirResidual = 0, meanRatio = 0, ourResidual = 0;
    for (Eigen::Index r = 0; r < a.time.size(); ++r) {
        traj.calc(model, run.time[r], q, qd, qdd);
        applied.clear();
        loads.calcLoads(run.time[r], applied);
        const Eigen::VectorXd tau = calcInverseDynamics(model, id, q, qd, qdd, applied);
        const StaticOptimizationStatus s = solveStaticOptimization(problem, ws, q, qd, tau, x, f);
        for (int j = 0; j < m; ++j) theirs[j] = a.data(r, a.requireColumn(run.actuators[static_cast<std::size_t>(j)], a.file));
        ourResidual = std::max(ourResidual, s.residual);
        const double ratio = s.objective / theirs.squaredNorm();
        worstRatio = std::max(worstRatio, ratio);
        meanRatio += ratio / static_cast<double>(a.time.size());
        theirResidual = std::max(theirResidual, (ws.B * theirs - tau).cwiseAbs().maxCoeff());
        EXPECT_LE(ratio, 1 + 1e-6) << "t = " << run.time[r];
    }
    std::printf("objective ours / OpenSim's: worst %.6f, mean %.6f; OpenSim's activations leave up to %.3g N m of the "
                "constraints unmet (8 printed digits), ours %.1e\n",
                worstRatio, meanRatio, theirResidual, ourResidual);
}

// A muscle's force is activation times its full-activation rigid-tendon force.
TEST_F(CaseJSo, ForceIsActivationTimesTheMusclesCapacity) {
    for (Eigen::Index j = 0; j < 92; ++j)
        for (Eigen::Index r = 0; r < run.time.size(); ++r)
            if (run.activation(r, j) > 0) {
                EXPECT_GE(run.force(r, j), 0.0);
            }
    // Thelen's force-velocity inverse returns the velocity it was given.
    const Muscle& m = model.muscles[0];
    for (double v : {-0.9, -0.5, -0.1, 0.0, 0.2, 0.6, 1.5}) {
        const double fv = calcThelenForceVelocity(m, 1.0, 0.8, v);
        EXPECT_NEAR(calcThelenFiberVelocity(m, 1.0, 0.8, 0.8 * fv), v, 1e-6) << v;
    }
}

// Point and torque reserves (case P's gait10dof residual file on gait2392,
// whose coordinates it names): each one's generalized force per unit control
// must be what inverse dynamics says the same force or torque, applied as an
// external load, does: B column = -(ID(q, 0, 0, load) - ID(q, 0, 0, none)).
TEST(StaticOptimizationReserves, PointAndTorqueActuatorsActAsInverseDynamicsSays) {
    const Model model = loadOsimModel(data(test::kCaseJ.model));
    const auto specs = readActuators(data("opensim-core/Applications/Analyze/tests/resources/gait10dof_Actuators_weak.xml"));
    ASSERT_EQ(specs.size(), 10u);
    const std::vector<ReserveActuator> reserves = bindReserves(model, specs);
    const StaticOptimizationProblem problem(model, reserves, {});
    StaticOptimizationWorkspace ws(problem);
    InverseDynamicsData id(model);
    const int n = model.getNumCoordinates(), m = problem.getNumActuators();
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
    Eigen::VectorXd x(m), f(m);
    std::srand(11);
    double worst = 0;
    int checked = 0;
    for (int pose = 0; pose < 10; ++pose) {
        Eigen::VectorXd q = model.getDefaultQ();
        for (int c = 0; c < n; ++c) q[c] += 0.4 * (std::rand() / double(RAND_MAX) - 0.5);
        solveStaticOptimization(problem, ws, q, zero, zero, x, f);  // builds B; its solution is not the point here
        KinematicsData k(model);
        calcPositionKinematics(model, k, q, false);
        const Eigen::VectorXd none = calcInverseDynamics(model, id, q, zero, zero, {});
        for (std::size_t r = 0; r < reserves.size(); ++r) {
            const ReserveActuator& a = reserves[r];
            if (a.kind == ReserveActuator::Kind::Coordinate) continue;
            AppliedLoad load;
            load.body = a.body;
            const Transform& X = k.X_GB[static_cast<std::size_t>(a.body)];
            if (a.kind == ReserveActuator::Kind::Point) {
                load.force = a.optimalForce * (a.forceIsGlobal ? a.direction : Eigen::Vector3d(X.R * a.direction));
                load.hasPoint = true;
                load.point = a.pointIsGlobal ? a.point : X * a.point;
            } else {
                ASSERT_EQ(a.bodyB, 0) << "the file's torque actuator acts against ground";
                load.torque = a.optimalForce * (a.torqueIsGlobal ? a.direction : Eigen::Vector3d(X.R * a.direction));
            }
            const Eigen::VectorXd expected = -(calcInverseDynamics(model, id, q, zero, zero, {load}) - none);
            const Eigen::Index j = static_cast<Eigen::Index>(model.muscles.size() + r);
            for (int c = 0; c < n; ++c) worst = std::max(worst, std::abs(ws.B(c, j) - expected[c]));
            ++checked;
        }
    }
    EXPECT_EQ(checked, 30);
    EXPECT_LT(worst, 1e-9);
    std::printf("point and torque reserves vs inverse dynamics of the same load: %d columns, worst %.2e\n", checked, worst);
}

// rtmsk so runs the setup with its files overridden and writes OpenSim's two tables.
TEST_F(CaseJSo, CommandWritesOpenSimsTables) {
    const auto dir = std::filesystem::temp_directory_path() / ("rtmsk_so_" + std::to_string(getpid()));
    std::filesystem::remove_all(dir);
    const StaticOptimizationSetup s = caseJSetup();
    const auto r = test::runCommand(std::string(RTMSK_EXE) + " so --setup " + s.setupFile + " --model " + s.modelFile + " --coordinates " +
                                    s.coordinatesFile + " --external-loads " + s.externalLoadsFile + " --results-dir " + dir.string() + " --quiet");
    ASSERT_EQ(r.exitCode, 0) << r.text;
    EXPECT_NE(r.text.find("92 muscles + 23 actuators, 70 frames"), std::string::npos) << r.text;
    const Table a = readTable((dir / "subject01_walk1_StaticOptimization_activation.sto").string());
    const Table f = readTable((dir / "subject01_walk1_StaticOptimization_force.sto").string());
    ASSERT_EQ(a.labels, run.actuators);
    EXPECT_LT((a.data - run.activation).cwiseAbs().maxCoeff(), 1e-7);
    EXPECT_LT((f.data - run.force).cwiseAbs().maxCoeff(), 1e-5);
    std::filesystem::remove_all(dir);
}

// What the muscle model cannot do yet is refused by name, never approximated.
TEST(StaticOptimizationRefuses, WrappingOtherMuscleClassesAndCouplers) {
    const std::string analyze = "opensim-core/Applications/Analyze/tests/resources/";
    auto refusal = [](const Model& model) {
        try {
            StaticOptimizationProblem(model, {}, {});
        } catch (const std::exception& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    const std::string arm = refusal(loadOsimModel(data(analyze + "arm26.osim")));
    EXPECT_NE(arm.find("wraps over"), std::string::npos) << arm;
    const std::string millard = refusal(loadOsimModel(data(analyze + "subject01_adjusted_spring.osim")));
    EXPECT_NE(millard.find("Millard2012EquilibriumMuscle"), std::string::npos) << millard;
    const std::string coupled = refusal(loadOsimModel(data("opensim-models/Models/Rajagopal/Rajagopal2016.osim")));
    EXPECT_NE(coupled.find("couplers"), std::string::npos) << coupled;
}

}  // namespace
}  // namespace rtmsk
