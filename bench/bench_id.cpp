// Inverse dynamics and filter benchmark, one core:
//  - per-frame ID (median, p99) for gait2392 with its two ground-reaction loads,
//    rtmsk's recursion against Simbody's residual-force computation (what
//    OpenSim's InverseDynamicsSolver runs), same frames, same run;
//  - joint loads come with the recursion at no extra pass;
//  - the real-time filter's cost per channel-sample, constant and variable dt.
//   bench_id [--frames 10000] [--pin CPU]
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "signal/filters.hpp"
#include "tools/id_tool.hpp"
#include "algorithm/inverse_dynamics.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "reference/simbody_inverse_dynamics.hpp"
#include "bench_support.hpp"
#include "case_j.hpp"
#include "machine_info.hpp"

using namespace rtmsk;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
    return bench::runBenchmark(
        argc, argv, "inverse dynamics of gait2392 (case J) against Simbody's residual forces, and the real-time filter",
        {{"--frames", "10000", "frames timed"}, bench::kPinOption}, [&](const bench::CommandLine& args) {
            const int frames = args.getInt("--frames");
            const std::string dir = bench::findDataDir();
            const bench::CaseJ caseJ(dir);
            const Model& model = caseJ.model;
            const CoordinateTrajectories& traj = caseJ.trajectories;
            const ExternalLoads& loads = caseJ.loads;
            const int n = model.getNumCoordinates();
            // Precompute the inputs so that only the solvers are timed.
            std::vector<Eigen::VectorXd> Q, QD, QDD;
            std::vector<std::vector<AppliedLoad>> L;
            const double t0 = 0.5, t1 = 2.4;
            for (int f = 0; f < 400; ++f) {
                const double t = t0 + (t1 - t0) * f / 399.0;
                Eigen::VectorXd q(n), qd(n), qdd(n);
                traj.calc(model, t, q, qd, qdd);
                Q.push_back(q), QD.push_back(qd), QDD.push_back(qdd);
                L.emplace_back();
                loads.calcLoads(t, L.back());
            }
            InverseDynamicsData ours(model);
            SimbodyInverseDynamics simbody(model);
            Eigen::VectorXd tau(n), tauRef(n);
            std::vector<double> a, b;
            double maxDiff = 0;
            for (int f = 0; f < frames; ++f) {
                const std::size_t k = static_cast<std::size_t>(f) % Q.size();
                auto s = Clock::now();
                tau = calcInverseDynamics(model, ours, Q[k], QD[k], QDD[k], L[k]);
                a.push_back(std::chrono::duration<double, std::micro>(Clock::now() - s).count());
                s = Clock::now();
                simbody.calcGeneralizedForces(Q[k], QD[k], QDD[k], L[k], tauRef);
                b.push_back(std::chrono::duration<double, std::micro>(Clock::now() - s).count());
                maxDiff = std::max(maxDiff, (tau - tauRef).cwiseAbs().maxCoeff());
            }
            const bench::Stats sa = bench::summarize(a), sb = bench::summarize(b);
            std::printf("\ninverse dynamics, gait2392 (23 dof, 12 bodies), 2 external loads, %d frames\n", frames);
            std::printf("  rtmsk recursion (tau + all joint loads)  median %6.2f us  p99 %6.2f us  mean %6.2f us\n", sa.median, sa.p99,
                        sa.mean);
            std::printf("  Simbody residual forces (OpenSim's way)  median %6.2f us  p99 %6.2f us  mean %6.2f us\n", sb.median, sb.p99,
                        sb.mean);
            std::printf("  speed-up (median) %.1fx; largest |tau difference| %.2e\n", sb.median / sa.median, maxDiff);

            for (bool variable : {false, true}) {
                const int channels = 23, samples = 200000;
                RealtimeLowpass lp(channels, 6.0);
                Eigen::VectorXd u = Eigen::VectorXd::Zero(channels);
                lp.reset(u);
                const auto s = Clock::now();
                for (int i = 0; i < samples; ++i) {
                    u[i % channels] = std::sin(0.001 * i);
                    lp.update(variable ? (i % 2 ? 0.005 : 0.0051) : 0.005, u);
                }
                const double ns = std::chrono::duration<double, std::nano>(Clock::now() - s).count() / (double(samples) * channels);
                std::printf("\nreal-time filter, %s dt: %.1f ns per channel-sample (23 channels)%s\n", variable ? "variable" : "constant",
                            ns, variable ? " - re-discretises (4x4 matrix exponential) on every sample" : "");
            }
            return 0;
        });
}
