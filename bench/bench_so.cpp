// Static optimisation benchmark, one core, gait2392 (92 Thelen muscles and
// 23 reserves, case J's walk, OpenSim 4.6's setup): per frame, rtmsk's muscle
// paths + muscle capacities + dual Newton solve, against what OpenSim's
// StaticOptimization runs on the same frames: Simbody's Optimizer with
// IPOPT (InteriorPoint) on OpenSim's formulation and settings (acceleration
// matching M^-1 (B x - tau) = 0 with a constant Jacobian, objective sum x^2,
// convergence 1e-4, 100 iterations, limited-memory history 500, warm start
// from the previous frame). Only IPOPT's optimize() is timed for the
// baseline; building its matrices is not. Reported: medians and p99 over the
// repeats, the ratio, and how far IPOPT's answers are from ours.
//   bench_so [--repeats 30] [--pin CPU]
#include <Simbody.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "algorithm/inverse_dynamics.hpp"
#include "multibody/geometry_path.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "parsers/setup/external_loads_setup.hpp"
#include "trial/external_loads.hpp"
#include "tools/id_tool.hpp"
#include "tools/so_tool.hpp"
#include "bench_support.hpp"
#include "case_j.hpp"
#include "machine_info.hpp"

using namespace rtmsk;
using Clock = std::chrono::steady_clock;

namespace {

// OpenSim's StaticOptimizationTarget for p = 2: linear constraints C x = d.
class OpenSimTarget : public SimTK::OptimizerSystem {
public:
    OpenSimTarget(const Eigen::MatrixXd& C, const Eigen::VectorXd& d) : OptimizerSystem(static_cast<int>(C.cols())), C_(C), d_(d) {
        setNumEqualityConstraints(static_cast<int>(C.rows()));
    }
    int objectiveFunc(const SimTK::Vector& x, bool, SimTK::Real& f) const override {
        f = 0;
        for (int i = 0; i < x.size(); ++i) f += x[i] * x[i];
        return 0;
    }
    int gradientFunc(const SimTK::Vector& x, bool, SimTK::Vector& g) const override {
        for (int i = 0; i < x.size(); ++i) g[i] = 2 * x[i];
        return 0;
    }
    int constraintFunc(const SimTK::Vector& x, bool, SimTK::Vector& c) const override {
        for (int r = 0; r < C_.rows(); ++r) {
            double s = -d_[r];
            for (int j = 0; j < C_.cols(); ++j) s += C_(r, j) * x[j];
            c[r] = s;
        }
        return 0;
    }
    int constraintJacobian(const SimTK::Vector&, bool, SimTK::Matrix& J) const override {
        for (int r = 0; r < C_.rows(); ++r)
            for (int j = 0; j < C_.cols(); ++j) J(r, j) = C_(r, j);
        return 0;
    }

private:
    const Eigen::MatrixXd& C_;
    const Eigen::VectorXd& d_;
};

}  // namespace

int main(int argc, char** argv) {
    return bench::runBenchmark(
        argc, argv, "static optimisation of case J's frames against Simbody's Optimizer (IPOPT) as OpenSim configures it",
        {{"--repeats", "30", "passes over the 70 frames"}, bench::kPinOption}, [&](const bench::CommandLine& args) {
            const int repeats = args.getInt("--repeats");
            const std::string dir = bench::findDataDir();
            const bench::CaseJ caseJ(dir);
            const Model& model = caseJ.model;
            const CoordinateTrajectories& traj = caseJ.trajectories;
            const ExternalLoads& loads = caseJ.loads;
            const StaticOptimizationProblem problem(
                model, bindActuators(model, readActuators(dir + "/opensim46/caseJ_so/subject01_SO_Actuators.xml")), {});
            const int n = model.getNumCoordinates(), m = problem.getNumActuators();
            // Case J's frames: the AnalyzeTool samples from 0.492 to 1.596 s.
            std::vector<Eigen::VectorXd> Q, QD, TAU;
            std::vector<Eigen::MatrixXd> MASS;
            InverseDynamicsData id(model);
            std::vector<AppliedLoad> applied;
            for (Eigen::Index i = 0; i < traj.time.size(); ++i) {
                const double t = traj.time[i];
                if (t < 0.492 - 1e-9 || t > 1.6) continue;
                Eigen::VectorXd q(n), qd(n), qdd(n);
                traj.calc(model, t, q, qd, qdd);
                applied.clear();
                loads.calcLoads(t, applied);
                TAU.push_back(calcInverseDynamics(model, id, q, qd, qdd, applied));
                // M column by column: ID of a unit acceleration minus ID of none (same q, no speed, no loads).
                const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
                const Eigen::VectorXd bias = calcInverseDynamics(model, id, q, zero, zero, {});
                Eigen::MatrixXd M(n, n);
                for (int c = 0; c < n; ++c) M.col(c) = calcInverseDynamics(model, id, q, zero, Eigen::VectorXd::Unit(n, c), {}) - bias;
                Q.push_back(q), QD.push_back(qd), MASS.push_back(M);
            }
            const int frames = static_cast<int>(Q.size());
            StaticOptimizationWorkspace ws(problem);
            Eigen::VectorXd x(m), f(m);
            std::vector<double> ours, paths, ipopt;
            std::vector<Eigen::VectorXd> oursX(static_cast<std::size_t>(frames));
            std::vector<Eigen::MatrixXd> B(static_cast<std::size_t>(frames));
            for (int rep = 0; rep < repeats; ++rep)
                for (int k = 0; k < frames; ++k) {
                    auto s = Clock::now();
                    solveStaticOptimization(problem, ws, Q[k], QD[k], TAU[k], x, f);
                    ours.push_back(std::chrono::duration<double, std::micro>(Clock::now() - s).count());
                    if (rep == 0) oursX[static_cast<std::size_t>(k)] = x, B[static_cast<std::size_t>(k)] = ws.B;
                    s = Clock::now();
                    calcPositionKinematics(model, ws.kinematics, Q[k], true);
                    for (const auto& muscle : model.muscles)
                        calcPathLengthAndMomentArms(model, model.paths[static_cast<std::size_t>(muscle.path)], ws.kinematics, Q[k],
                                                    ws.momentArms);
                    paths.push_back(std::chrono::duration<double, std::micro>(Clock::now() - s).count());
                }
            // IPOPT, as OpenSim configures it, warm-started frame to frame.
            SimTK::Vector lower(m), upper(m), guess(m, 0.0);
            for (int j = 0; j < m; ++j) lower[j] = ws.lower[j], upper[j] = ws.upper[j];
            double worstX = 0, worstObjectiveRatio = 0, worstResidual = 0;
            int failures = 0;
            for (int rep = 0; rep < std::max(1, repeats / 10); ++rep)
                for (int k = 0; k < frames; ++k) {
                    const Eigen::MatrixXd C = MASS[k].partialPivLu().solve(B[static_cast<std::size_t>(k)]);
                    const Eigen::VectorXd d = MASS[k].partialPivLu().solve(TAU[k]);
                    OpenSimTarget target(C, d);
                    target.setParameterLimits(lower, upper);
                    SimTK::Optimizer optimizer(target, SimTK::InteriorPoint);
                    optimizer.setConvergenceTolerance(1e-4);
                    optimizer.setMaxIterations(100);
                    optimizer.useNumericalGradient(false);
                    optimizer.useNumericalJacobian(false);
                    optimizer.setLimitedMemoryHistory(500);
                    optimizer.setAdvancedBoolOption("warm_start", true);
                    optimizer.setAdvancedRealOption("obj_scaling_factor", 1);
                    optimizer.setAdvancedRealOption("nlp_scaling_max_gradient", 1);
                    SimTK::Vector xi = guess;
                    const auto s = Clock::now();
                    try {
                        optimizer.optimize(xi);
                    } catch (const std::exception&) {
                        ++failures;
                    }
                    ipopt.push_back(std::chrono::duration<double, std::micro>(Clock::now() - s).count());
                    guess = xi;
                    Eigen::VectorXd xe(m);
                    for (int j = 0; j < m; ++j) xe[j] = xi[j];
                    const Eigen::VectorXd& xo = oursX[static_cast<std::size_t>(k)];
                    worstX = std::max(worstX, (xe - xo).cwiseAbs().maxCoeff());
                    worstObjectiveRatio = std::max(worstObjectiveRatio, xe.squaredNorm() / xo.squaredNorm());
                    worstResidual = std::max(worstResidual, (B[static_cast<std::size_t>(k)] * xe - TAU[k]).cwiseAbs().maxCoeff());
                }
            const bench::Stats so = bench::summarize(ours), pa = bench::summarize(paths), ip = bench::summarize(ipopt);
            std::printf("\nstatic optimisation, gait2392: 92 muscles + 23 reserves, %d frames of case J x %d repeats\n", frames, repeats);
            std::printf("  rtmsk per frame (paths + capacities + solve)   median %8.1f us  p99 %8.1f us\n", so.median, so.p99);
            std::printf("    of which the muscle paths alone              median %8.1f us  p99 %8.1f us\n", pa.median, pa.p99);
            std::printf("  IPOPT (Simbody Optimizer, OpenSim's settings)  median %8.1f us  p99 %8.1f us  (solve only, %zu solves)\n",
                        ip.median, ip.p99, ipopt.size());
            std::printf(
                "  ratio (median) %.1fx; IPOPT vs rtmsk: largest |x difference| %.2e, objective up to %.6f x ours, "
                "IPOPT's constraint residual up to %.2e N m; %d IPOPT failures\n",
                ip.median / so.median, worstX, worstObjectiveRatio, worstResidual, failures);
            return 0;
        });
}
