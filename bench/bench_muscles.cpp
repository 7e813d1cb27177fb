// Muscle path benchmark, one core: per frame, gait2392's 92 muscle paths
// (length and the moment arms about all 23 coordinates, analytic), against
// the same by central differences of the length (46 extra kinematics passes
// and path lengths per frame), same frames, same run. Then wrapping's cost:
// Rajagopal2016's 80 paths (46 PathWraps over its 40 cylinders) in poses
// about its default, against the same paths with their wraps removed.
//   bench_muscles [--frames 10000] [--pin CPU]
#include <algorithm>
#include <random>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "multibody/geometry_path.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "tools/id_tool.hpp"
#include "bench_support.hpp"
#include "case_j.hpp"
#include "machine_info.hpp"

using namespace rtmsk;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
    return bench::runBenchmark(
        argc, argv, "muscle path lengths and moment arms (gait2392; Rajagopal2016 with its wraps) against central differences",
        {{"--frames", "10000", "poses timed"}, bench::kPinOption}, [&](const bench::CommandLine& args) {
            const int frames = args.getInt("--frames");
            const std::string dir = bench::findDataDir();
            const bench::CaseJ caseJ(dir);
            const Model& model = caseJ.model;
            const CoordinateTrajectories& traj = caseJ.trajectories;
            const int n = model.getNumCoordinates();
            const auto np = static_cast<Eigen::Index>(model.paths.size());
            std::vector<Eigen::VectorXd> Q;
            for (int f = 0; f < 400; ++f) {
                Eigen::VectorXd q(n), qd(n), qdd(n);
                traj.calc(model, 0.5 + 1.9 * f / 399.0, q, qd, qdd);
                Q.push_back(q);
            }
            KinematicsData k(model), kf(model);
            Eigen::MatrixXd r(n, np), rfd(n, np);
            Eigen::VectorXd lengths(np), lp(np), lm(np), q(n);
            std::vector<double> analytic, differences;
            double worst = 0;
            const double h = 1e-6;
            for (int f = 0; f < frames; ++f) {
                const Eigen::VectorXd& qf = Q[static_cast<std::size_t>(f) % Q.size()];
                auto s = Clock::now();
                calcPositionKinematics(model, k, qf, true);
                for (Eigen::Index p = 0; p < np; ++p)
                    lengths[p] = calcPathLengthAndMomentArms(model, model.paths[static_cast<std::size_t>(p)], k, qf, r.col(p));
                analytic.push_back(std::chrono::duration<double, std::micro>(Clock::now() - s).count());
                s = Clock::now();
                for (int c = 0; c < n; ++c) {
                    q = qf;
                    q[c] += h;
                    calcPositionKinematics(model, kf, q, false);
                    for (Eigen::Index p = 0; p < np; ++p) lp[p] = calcPathLength(model, model.paths[static_cast<std::size_t>(p)], kf, q);
                    q[c] -= 2 * h;
                    calcPositionKinematics(model, kf, q, false);
                    for (Eigen::Index p = 0; p < np; ++p) lm[p] = calcPathLength(model, model.paths[static_cast<std::size_t>(p)], kf, q);
                    rfd.row(c) = -(lp - lm).transpose() / (2 * h);
                }
                differences.push_back(std::chrono::duration<double, std::micro>(Clock::now() - s).count());
                worst = std::max(worst, (r - rfd).cwiseAbs().maxCoeff());
            }
            const bench::Stats a = bench::summarize(analytic), d = bench::summarize(differences);
            std::printf("\nmuscle paths, gait2392 (92 muscles, 23 coordinates, no wrapping), %d frames\n", frames);
            std::printf("  analytic lengths + moment arms      median %7.2f us  p99 %7.2f us\n", a.median, a.p99);
            std::printf("  central differences of the length   median %7.2f us  p99 %7.2f us\n", d.median, d.p99);
            std::printf("  ratio (median) %.1fx; largest |moment arm difference| %.2e m\n", d.median / a.median, worst);

            const Model wrapped = loadOsimModel(dir + "/opensim-models/Models/Rajagopal/Rajagopal2016.osim");
            Model straight = wrapped;
            int wraps = 0;
            for (auto& path : straight.paths) {
                wraps += static_cast<int>(path.wraps.size());
                path.wraps.clear();
            }
            const int nw = wrapped.getNumCoordinates();
            std::mt19937 rng(5);
            std::normal_distribution<double> noise(0, 0.3);
            std::vector<Eigen::VectorXd> poses;
            for (int f = 0; f < 400; ++f) {
                Eigen::VectorXd qw = wrapped.getDefaultQ();
                for (int c = 0; c < nw; ++c)
                    if (wrapped.coordinates[static_cast<std::size_t>(c)].motionType != MotionType::Translational &&
                        !wrapped.coordinates[static_cast<std::size_t>(c)].locked)
                        qw[c] += noise(rng);
                wrapped.applyCouplers(qw);
                poses.push_back(qw);
            }
            auto timePaths = [&](const Model& m) {
                KinematicsData kw(m);
                Eigen::VectorXd rw(nw);
                std::vector<double> us;
                double total = 0;
                for (int f = 0; f < frames; ++f) {
                    const Eigen::VectorXd& qw = poses[static_cast<std::size_t>(f) % poses.size()];
                    const auto s = Clock::now();
                    calcPositionKinematics(m, kw, qw, true);
                    for (const auto& path : m.paths) total += calcPathLengthAndMomentArms(m, path, kw, qw, rw);
                    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - s).count());
                }
                return std::pair{bench::summarize(us), total / frames};
            };
            const auto [w, wrappedLength] = timePaths(wrapped);
            const auto [st, straightLength] = timePaths(straight);
            std::printf("\nmuscle paths, Rajagopal2016 (%zu paths, %d wraps over %zu cylinders, %d coordinates), %d frames\n",
                        wrapped.paths.size(), wraps, wrapped.wrapObjects.size(), nw, frames);
            std::printf("  with wrapping      median %7.2f us  p99 %7.2f us\n", w.median, w.p99);
            std::printf("  wraps removed      median %7.2f us  p99 %7.2f us\n", st.median, st.p99);
            std::printf("  ratio (median) %.2fx; wrapping lengthens the paths by %.1f mm in all, per pose\n", w.median / st.median,
                        1e3 * (wrappedLength - straightLength));
            return 0;
        });
}
