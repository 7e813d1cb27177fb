// The IK solver's numerics against references nobody here wrote: its
// tree-pattern Cholesky against Eigen's dense one, and its optimum against
// central finite differences of the objective, evaluated from the kinematics
// alone (no Jacobian, no normal equations: whatever the solver forms them from,
// a wrong Hessian or gradient would leave a frame off the stationary point).
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>

#include "algorithm/ik/ik.hpp"
#include "algorithm/ik/sparse_cholesky.hpp"
#include "multibody/kinematics.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "parsers/setup/ik_setup.hpp"
#include "tools/ik_tool.hpp"
#include "test_support.hpp"

using namespace rtmsk;
using namespace rtmsk::test;

namespace {

// A skeleton-shaped pattern: a 3-variable root, then two chains hanging off
// it (4 and 5 variables). Variable v's ancestors: the chain above it and the root.
std::vector<std::vector<int>> makeAncestors() {
    std::vector<std::vector<int>> up(12);
    for (int v = 1; v < 3; ++v)
        for (int a = 0; a < v; ++a) up[v].push_back(a);
    for (int chainStart : {3, 7})
        for (int v = chainStart; v < (chainStart == 3 ? 7 : 12); ++v) {
            up[v] = {0, 1, 2};
            for (int a = chainStart; a < v; ++a) up[v].push_back(a);
        }
    return up;
}

const char* const kGait2392Setup = "opensim-models/Pipelines/Gait2392_Simbody/subject01_Setup_IK.xml";
const char* const kGait2392Model = "opensim-models/Pipelines/Gait2392_Simbody/OutputReference/subject01_simbody.osim";
const char* const kRajagopalSetup = "opensim-models_c71a184/Pipelines/Rajagopal/Setup_IK.xml";
const char* const kRajagopalModel = "opensim-models_c71a184/Pipelines/Rajagopal/outputReference/subject01_registered.osim";

// A trial as its IK setup names it, bound to the model's markers (the first markerLimit of them).
struct IkTrial {
    IkSetup setup;
    Model model;
    MarkerTrajectories trc;
    IkTaskBinding bind;
};
IkTrial loadIkTrial(const char* setupFile, const char* modelFile, int markerLimit = std::numeric_limits<int>::max()) {
    IkTrial t{readIkSetup(data(setupFile)), loadOsimModel(data(modelFile)), {}, {}};
    t.trc = readTrc(t.setup.markerFile);
    IkTrialOptions options;
    options.tasks = t.setup.tasks;
    t.bind = bindIkTrial(t.model, t.trc, options);
    if (markerLimit < static_cast<int>(t.bind.markerTasks.size())) {
        t.bind.markerTasks.resize(static_cast<std::size_t>(markerLimit));
        t.bind.sourceMarker.resize(static_cast<std::size_t>(markerLimit));
    }
    return t;
}

}  // namespace

TEST(SparseCholesky, SolvesAsEigensDenseFactorWithShiftAndHeldVariables) {
    const auto up = makeAncestors();
    const int n = static_cast<int>(up.size());
    std::mt19937 rng(7);
    std::normal_distribution<double> normal;
    // J^T J of rows that each touch one variable and its ancestors, as a marker does.
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(60, n);
    for (int r = 0; r < 60; ++r) {
        const int v = r % n;
        J(r, v) = normal(rng);
        for (int a : up[static_cast<std::size_t>(v)]) J(r, a) = normal(rng);
    }
    const Eigen::MatrixXd A = J.transpose() * J;
    std::vector<std::vector<char>> pattern(n, std::vector<char>(n, 0));
    int below = 0;
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < n; ++k) {
            pattern[i][k] = A(i, k) != 0;
            below += i > k && A(i, k) != 0;
        }
    std::vector<int> order;  // deepest first, as IkProblem orders them
    for (int v = n - 1; v >= 0; --v) order.push_back(v);
    SparseCholesky cholesky(pattern, order);
    EXPECT_EQ(cholesky.getNumFactorEntries(), below) << "a tree eliminated leaves first fills in nothing";

    Eigen::VectorXd shift = Eigen::VectorXd::Constant(n, 1e-3);
    std::vector<char> held(n, 0);
    held[4] = held[9] = 1;
    Eigen::MatrixXd reference = A;
    reference.diagonal() += shift;
    for (int v = 0; v < n; ++v)
        if (held[v]) {
            reference.row(v).setZero();
            reference.col(v).setZero();
            reference(v, v) = 1;
        }
    const Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(n, [&] { return normal(rng); });
    const Eigen::VectorXd expected = reference.llt().solve(b);
    ASSERT_TRUE(cholesky.factorize(A, shift, held));
    Eigen::VectorXd x = b;
    cholesky.solveInPlace(x);
    EXPECT_LT((x - expected).norm(), 1e-12 * expected.norm());
    EXPECT_GT(cholesky.getSmallestPivotRatio(), 0);
    EXPECT_LE(cholesky.getSmallestPivotRatio(), 1);

    // A direction the matrix does not determine (two variables that move
    // every row alike, as two coordinates no marker tells apart) shows as a
    // pivot ratio near 0.
    Eigen::MatrixXd alike = J;
    alike.col(10) = alike.col(11);
    const Eigen::MatrixXd singular = alike.transpose() * alike;
    ASSERT_TRUE(cholesky.factorize(singular, Eigen::VectorXd::Constant(n, 1e-14), std::vector<char>(n, 0)));
    EXPECT_LT(cholesky.getSmallestPivotRatio(), 1e-6);
    // Not positive definite: refused, not a factor of garbage.
    EXPECT_FALSE(cholesky.factorize(-A, Eigen::VectorXd::Zero(n), std::vector<char>(n, 0)));
}

TEST(IkOptimum, EveryFrameIsAStationaryPointByFiniteDifferences) {
    // gait2392 with its 31 markers, case J's first 40 frames, warm-started as live IK is.
    const IkTrial trial = loadIkTrial(kGait2392Setup, kGait2392Model);
    const Model& model = trial.model;
    const MarkerTrajectories& trc = trial.trc;
    const IkTaskBinding& bind = trial.bind;
    IkSettings settings;
    settings.accuracy = 1e-9;  // far below the finite differences' resolution
    const IkProblem problem(model, bind.markerTasks, {}, settings);
    IkWorkspace ws(problem);
    const int nm = static_cast<int>(bind.markerTasks.size());
    double weightTotal = 0;
    for (const auto& t : bind.markerTasks) weightTotal += t.weight;
    Eigen::Matrix3Xd obs(3, nm);
    KinematicsData kin(model);
    const auto objective = [&](const Eigen::VectorXd& q) {
        calcPositionKinematics(model, kin, q, false);
        double f = 0;
        for (int i = 0; i < nm; ++i)
            f += bind.markerTasks[i].weight * (calcMarkerLocation(model, kin, bind.markerTasks[i].marker) - obs.col(i)).squaredNorm();
        return 0.5 * f / weightTotal;
    };
    double worst = 0;
    for (int frame = 0; frame < 40; ++frame) {
        for (int i = 0; i < nm; ++i) obs.col(i) = trc.xyz.block<1, 3>(frame, 3 * bind.sourceMarker[i]).transpose();
        const IkFrameResult& r = solveIkFrame(problem, ws, obs, Eigen::VectorXd());
        ASSERT_TRUE(r.converged) << "frame " << frame;
        EXPECT_NEAR(r.objective, objective(r.q), 1e-12 * objective(r.q)) << "frame " << frame;
        // Central differences, step h: truncation error ~h^2 f''' and rounding
        // ~eps f / h, both far below the gradient one step of 1e-3 away has.
        for (int c = 0; c < model.getNumCoordinates(); ++c) {
            const Coordinate& coordinate = model.coordinates[c];
            if (coordinate.locked) continue;
            const double h = 1e-6;
            Eigen::VectorXd plus = r.q, minus = r.q;
            plus[c] += h;
            minus[c] -= h;
            if (coordinate.clamped && (plus[c] > coordinate.rangeMax || minus[c] < coordinate.rangeMin)) continue;  // on a bound
            const double gradient = (objective(plus) - objective(minus)) / (2 * h);
            Eigen::VectorXd away = r.q;
            away[c] += 1e-3;
            plus = away, minus = away;
            plus[c] += h;
            minus[c] -= h;
            const double gradientAway = (objective(plus) - objective(minus)) / (2 * h);
            if (gradientAway == 0) continue;  // no marker moves it (the toes' mtp angles)
            const double relative = std::abs(gradient) / std::abs(gradientAway);
            worst = std::max(worst, relative);
            EXPECT_LT(relative, 1e-4) << "frame " << frame << " coordinate " << coordinate.name << ": gradient " << gradient
                                      << " at the solution, " << gradientAway << " 1e-3 away";
        }
    }
    std::printf("worst |gradient| at the solution / 1e-3 away: %.2e\n", worst);
}

namespace {

// The IK objective at the solver variables x, from the kinematics and the
// couplers' functions alone (as IkProblem's comment writes it), for finite differences.
struct ObjectiveByKinematics {
    const Model& model;
    const IkProblem& problem;
    const Eigen::Matrix3Xd& obs;
    const Eigen::VectorXd& targets;
    KinematicsData kin{model};

    double operator()(const Eigen::VectorXd& x) {
        Eigen::VectorXd q = model.getDefaultQ();
        const auto& variables = problem.getVariableCoordinates();
        for (std::size_t v = 0; v < variables.size(); ++v) q[variables[v]] = x[static_cast<Eigen::Index>(v)];
        const double constraintWeight = problem.getSettings().constraintWeight;
        if (std::isinf(constraintWeight))
            for (const auto& c : model.couplers) q[c.dependent] = c.function.calcValue(q[c.independent]);
        calcPositionKinematics(model, kin, q, false);
        double weighted = 0, weightTotal = 0;
        const auto& tasks = problem.getMarkerTasks();
        for (std::size_t i = 0; i < tasks.size(); ++i) {
            weighted +=
                tasks[i].weight * (calcMarkerLocation(model, kin, tasks[i].marker) - obs.col(static_cast<Eigen::Index>(i))).squaredNorm();
            weightTotal += tasks[i].weight;
        }
        double f = 0.5 * weighted / weightTotal;
        const auto& coordinateTasks = problem.getCoordinateTasks();
        for (std::size_t j = 0; j < coordinateTasks.size(); ++j) {
            const double e = q[coordinateTasks[j].coordinate] - targets[static_cast<Eigen::Index>(j)];
            f += 0.5 * coordinateTasks[j].weight * e * e;
        }
        if (!std::isinf(constraintWeight))
            for (const auto& c : model.couplers) {
                const double e = q[c.dependent] - c.function.calcValue(q[c.independent]);
                f += 0.5 * constraintWeight * e * e;
            }
        return f;
    }
};

// Newton's Hessian (and the gradient) at poses near a trial's frames against
// second central differences of ObjectiveByKinematics; Gauss-Newton's must
// differ from it by more than the check resolves, or the check would not
// see the curvature term at all.
void checkNewtonHessianByFiniteDifferences(const char* setupFile, const char* modelFile, double constraintWeight,
                                           bool withCoordinateTasks) {
    const IkTrial trial = loadIkTrial(setupFile, modelFile);
    const Model& model = trial.model;
    const MarkerTrajectories& trc = trial.trc;
    const IkTaskBinding& bind = trial.bind;
    IkSettings settings;
    settings.constraintWeight = constraintWeight;
    const IkProblem problem(model, bind.markerTasks, withCoordinateTasks ? bind.coordinateTasks : std::vector<CoordinateTask>{}, settings);
    ASSERT_GT(problem.getNumVariables(), 10);
    IkWorkspace ws(problem);
    const int nm = static_cast<int>(bind.markerTasks.size());
    Eigen::Matrix3Xd obs(3, nm);
    Eigen::VectorXd targets(static_cast<Eigen::Index>(problem.getCoordinateTasks().size()));
    for (Eigen::Index j = 0; j < targets.size(); ++j)
        targets[j] = 0.1 * static_cast<double>(j % 3);  // away from the solution: rows with residuals
    ObjectiveByKinematics objective{model, problem, obs, targets};
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> jitter(-0.05, 0.05);
    const int n = problem.getNumVariables();
    constexpr double kTolerance = 1e-7;  // of the Hessian's largest entry
    double worstNewton = 0, worstGradient = 0, gaussNewtonGap = 0;
    for (int frame = 0; frame < 60; frame += 20) {
        for (int i = 0; i < nm; ++i) obs.col(i) = trc.xyz.block<1, 3>(frame, 3 * bind.sourceMarker[i]).transpose();
        solveIkFrame(problem, ws, obs, targets);
        // Off the optimum by a few degrees (and centimetres): larger residuals, a larger curvature term.
        Eigen::VectorXd x(n);
        for (int v = 0; v < n; ++v) {
            const Coordinate& c = model.coordinates[problem.getVariableCoordinates()[v]];
            x[v] = std::clamp(ws.getResult().q[problem.getVariableCoordinates()[v]] + jitter(rng), c.rangeMin + 0.01, c.rangeMax - 0.01);
        }
        const IkDerivatives d = calcIkDerivatives(problem, ws, obs, targets, x);
        EXPECT_NEAR(d.objective, objective(x), 1e-12 * objective(x));
        // Truncation ~h^2 f'''' and rounding ~eps f / h^2: at h = 1e-4 both far below kTolerance of the Hessian's scale.
        const double h = 1e-4;
        Eigen::MatrixXd fd(n, n);
        Eigen::VectorXd fdGradient(n);
        for (int a = 0; a < n; ++a) {
            Eigen::VectorXd e = Eigen::VectorXd::Zero(n);
            e[a] = h;
            fdGradient[a] = (objective(x + e) - objective(x - e)) / (2 * h);
            for (int b = 0; b <= a; ++b) {
                Eigen::VectorXd f = Eigen::VectorXd::Zero(n);
                f[b] = h;
                fd(a, b) = fd(b, a) =
                    (objective(x + e + f) - objective(x + e - f) - objective(x - e + f) + objective(x - e - f)) / (4 * h * h);
            }
        }
        const double scale = fd.cwiseAbs().maxCoeff();
        worstNewton = std::max(worstNewton, (d.newtonHessian - fd).cwiseAbs().maxCoeff() / scale);
        gaussNewtonGap = std::max(gaussNewtonGap, (d.gaussNewtonHessian - fd).cwiseAbs().maxCoeff() / scale);
        worstGradient = std::max(worstGradient, (d.gradient - fdGradient).cwiseAbs().maxCoeff() / fdGradient.cwiseAbs().maxCoeff());
        for (int a = 0; a < n; ++a)
            for (int b = 0; b < n; ++b)
                EXPECT_NEAR(d.newtonHessian(a, b), fd(a, b), kTolerance * scale)
                    << model.coordinates[problem.getVariableCoordinates()[a]].name << " x "
                    << model.coordinates[problem.getVariableCoordinates()[b]].name << " (Gauss-Newton " << d.gaussNewtonHessian(a, b)
                    << "), frame " << frame;
    }
    std::printf("%s: worst |Newton - FD| %.1e, |Gauss-Newton - FD| %.1e of the Hessian's largest entry; gradient %.1e\n", modelFile,
                worstNewton, gaussNewtonGap, worstGradient);
    EXPECT_LT(worstGradient, 1e-7);
    EXPECT_GT(gaussNewtonGap, 10 * kTolerance) << "the curvature term is too small here to be checked";
}

}  // namespace

// gait2392: CustomJoints with three rotations, knees that translate along splines of the angle.
TEST(IkNewtonHessian, EqualsSecondDifferencesOnGait2392) {
    checkNewtonHessianByFiniteDifferences(kGait2392Setup, kGait2392Model,
                                          std::numeric_limits<double>::infinity(), true);
}

// Rajagopal: walker knees (rotations and translations all splines of one
// angle) and exact couplers; then the same couplers as penalties.
TEST(IkNewtonHessian, EqualsSecondDifferencesOnRajagopalWithCouplers) {
    checkNewtonHessianByFiniteDifferences(kRajagopalSetup, kRajagopalModel,
                                          std::numeric_limits<double>::infinity(), true);
    checkNewtonHessianByFiniteDifferences(kRajagopalSetup, kRajagopalModel, 20.0,
                                          true);
}

namespace {

// Newton's steps and Gauss-Newton's, frame by frame on the same trial, from
// the same warm starts: every frame's objective as low (to 1e-9 relative, the
// bench's gate), in fewer iterations where Newton is taken. With 14 markers
// Rajagopal leaves directions undetermined, Newton is refused and the frames
// go on with Gauss-Newton: still the same optimum.
void checkNewtonReachesGaussNewtonsOptimum(const char* setupFile, const char* modelFile, int markerLimit, bool expectFewerIterations) {
    const IkTrial trial = loadIkTrial(setupFile, modelFile, markerLimit);
    const Model& model = trial.model;
    const MarkerTrajectories& trc = trial.trc;
    const IkTaskBinding& bind = trial.bind;
    IkSettings settings;
    settings.accuracy = trial.setup.accuracy;
    settings.constraintWeight = trial.setup.constraintWeight;
    const IkProblem newton(model, bind.markerTasks, bind.coordinateTasks, settings);
    settings.newtonHessian = false;
    const IkProblem gaussNewton(model, bind.markerTasks, bind.coordinateTasks, settings);
    IkWorkspace newtonWs(newton), gaussNewtonWs(gaussNewton);
    const int nm = static_cast<int>(bind.markerTasks.size());
    Eigen::Matrix3Xd obs(3, nm);
    Eigen::VectorXd targets(static_cast<Eigen::Index>(bind.coordinateTasks.size()));
    for (std::size_t j = 0; j < bind.coordinateTasks.size(); ++j)
        targets[static_cast<Eigen::Index>(j)] =
            model.coordinates[static_cast<std::size_t>(bind.coordinateTasks[j].coordinate)].defaultValue;
    long newtonIterations = 0, gaussNewtonIterations = 0;
    double worstExcess = -1;
    const int frames = std::min(150, static_cast<int>(trc.time.size()));
    for (int frame = 0; frame < frames; ++frame) {
        for (int i = 0; i < nm; ++i) obs.col(i) = trc.xyz.block<1, 3>(frame, 3 * bind.sourceMarker[static_cast<std::size_t>(i)]).transpose();
        const IkFrameResult& a = solveIkFrame(newton, newtonWs, obs, targets);
        const IkFrameResult& b = solveIkFrame(gaussNewton, gaussNewtonWs, obs, targets);
        ASSERT_TRUE(a.converged && b.converged) << "frame " << frame;
        const double excess = (a.objective - b.objective) / b.objective;
        worstExcess = std::max(worstExcess, excess);
        EXPECT_LT(excess, 1e-9) << "frame " << frame;
        if (frame > 0)
            newtonIterations += a.iterations, gaussNewtonIterations += b.iterations;  // the first assembles from the default pose
    }
    std::printf("%s, %d markers: worst objective excess %.1e, iterations per frame %.2f (Newton) vs %.2f\n", modelFile, nm, worstExcess,
                static_cast<double>(newtonIterations) / (frames - 1), static_cast<double>(gaussNewtonIterations) / (frames - 1));
    if (expectFewerIterations) {
        EXPECT_LT(newtonIterations, gaussNewtonIterations * 0.85);
    }
}

}  // namespace

TEST(IkNewtonSteps, ReachGaussNewtonsOptimumInFewerIterations) {
    checkNewtonReachesGaussNewtonsOptimum(kGait2392Setup, kGait2392Model, 1000, true);
    checkNewtonReachesGaussNewtonsOptimum(kRajagopalSetup, kRajagopalModel, 1000,
                                          true);
    checkNewtonReachesGaussNewtonsOptimum(kRajagopalSetup, kRajagopalModel, 14,
                                          false);
}

// A worker that took frame 0 and then nothing while the others went on
// (starved, or one of many) solves frame k from its own pose of frame 0
// unless it is offered a newer one (IkWorkspace::offerWarmStart): offered
// the pose of frame k-1, it lands where sequential IK does, to the accuracy.
TEST(IkWarmStart, AWorkerOfferedAnotherWorkersPoseSolvesAsSequentialIk) {
    const IkTrial trial = loadIkTrial(kGait2392Setup, kGait2392Model);
    const Model& model = trial.model;
    const IkTaskBinding& bind = trial.bind;
    IkSettings settings;
    settings.outlierMedianFactor = 10;  // as live IK (pipeline [ik])
    const IkProblem problem(model, bind.markerTasks, {}, settings);
    const int nm = static_cast<int>(bind.markerTasks.size()), frames = trial.trc.getNumFrames();
    Eigen::Matrix3Xd obs(3, nm);
    const auto observe = [&](int frame) {
        for (int i = 0; i < nm; ++i) obs.col(i) = trial.trc.xyz.block<1, 3>(frame, 3 * bind.sourceMarker[i]).transpose();
    };
    IkWorkspace sequential(problem);
    Eigen::MatrixXd reference(frames, model.getNumCoordinates());
    for (int f = 0; f < frames; ++f) {
        observe(f);
        sequential.setFrameTime(trial.trc.time[f]);
        reference.row(f) = solveIkFrame(problem, sequential, obs, Eigen::VectorXd()).q.transpose();
    }
    const auto worstDegrees = [&](const Eigen::VectorXd& q, int f) {
        double worst = 0;
        for (int c = 0; c < model.getNumCoordinates(); ++c)
            if (model.coordinates[c].motionType != MotionType::Translational) worst = std::max(worst, std::abs(q[c] - reference(f, c)) * 180 / M_PI);
        return worst;
    };
    double worstStale = 0, worstOffered = 0;
    for (int k = 10; k < frames; k += 10) {
        IkWorkspace stale(problem), offered(problem);
        for (IkWorkspace* ws : {&stale, &offered}) {
            observe(0);
            ws->setFrameTime(trial.trc.time[0]);
            solveIkFrame(problem, *ws, obs, Eigen::VectorXd());
            observe(k);
            ws->setFrameTime(trial.trc.time[k]);
        }
        const Eigen::VectorXd previous = reference.row(k - 1).transpose();
        EXPECT_TRUE(offered.offerWarmStart(previous.data(), trial.trc.time[k - 1]));
        worstStale = std::max(worstStale, worstDegrees(solveIkFrame(problem, stale, obs, Eigen::VectorXd()).q, k));
        const double d = worstDegrees(solveIkFrame(problem, offered, obs, Eigen::VectorXd()).q, k);
        worstOffered = std::max(worstOffered, d);
        EXPECT_LT(d, 1e-2) << "frame " << k;
        // An older pose, or one after the frame, is not taken.
        const Eigen::VectorXd older = reference.row(0).transpose(), later = reference.row(std::min(k + 1, frames - 1)).transpose();
        offered.setFrameTime(trial.trc.time[k]);
        EXPECT_FALSE(offered.offerWarmStart(older.data(), trial.trc.time[0]));
        EXPECT_FALSE(offered.offerWarmStart(later.data(), trial.trc.time[k] + 1));
    }
    std::printf("frame k from frame 0's pose: worst %.4f deg off sequential IK; from frame k-1's (offered): %.6f deg\n", worstStale, worstOffered);
}
