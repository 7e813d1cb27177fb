// IMU IK benchmark: per-frame solve time of rtmsk's orientation IK against
// Simbody's Assembler with an OrientationSensors goal (the solver inside
// OpenSense's IMUInverseKinematicsTool), on the same frames at the same
// accuracy, measured in the same run: the OpenSense tutorial's 8 IMUs on the
// calibrated Rajagopal model (OpenSim 4.6's), its walk from 10.5 to 17 s
// played forwards and backwards.
//   bench_imu [--frames 10000] [--assembler-frames 650] [--pin CPU]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "parsers/osim/osim_loader.hpp"
#include "reference/simbody_system.hpp"
#include "tools/imu_tool.hpp"
#include "assembler_tracking.hpp"
#include "bench_support.hpp"
#include "machine_info.hpp"

using namespace rtmsk;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
    return bench::runBenchmark(
        argc, argv, "IMU (orientation) IK of the OpenSense tutorial against Simbody's Assembler",
        {{"--frames", "10000", "frames timed"},
         {"--assembler-frames", "650", "frames the Assembler solves, the same ones"},
         bench::kPinOption},
        [&](const bench::CommandLine& args) {
            const int frames = args.getInt("--frames"), assemblerFrames = args.getInt("--assembler-frames");
            const std::string dir = bench::findDataDir();
            ImuIkSetup setup = readImuIkSetup(dir + "/opensim46/imu/imuInverseKinematics_Setup.xml");
            const Model model = loadOsimModel(dir + "/opensim46/imu/Rajagopal2015_opensense_calibrated.osim");
            const QuaternionTable table =
                readQuaternionTable(dir + "/opensim-models/Tutorials/Inverese_Kinematics_with_IMUs/walking_orientations.sto");
            const GroundOrientations g = toGroundOrientations(table, makeSensorToOpenSim(setup.sensorToOpenSim));
            std::vector<OrientationTask> tasks;
            std::vector<std::size_t> column;
            for (std::size_t i = 0; i < model.imus.size(); ++i)
                for (std::size_t c = 0; c < g.sensors.size(); ++c)
                    if (g.sensors[c] == model.imus[i].name) tasks.push_back({static_cast<int>(i), 1.0}), column.push_back(c);
            std::vector<Eigen::Index> rows;
            for (Eigen::Index i = 0; i < g.time.size(); ++i)
                if (g.time[i] >= setup.timeRange->first && g.time[i] <= setup.timeRange->second) rows.push_back(i);
            const int n = static_cast<int>(rows.size()), period = 2 * (n - 1);
            auto rowOf = [&](int f) {
                const int m = f % period;
                return rows[static_cast<std::size_t>(m < n ? m : period - m)];
            };
            IkSettings settings;
            settings.accuracy = setup.accuracy;
            const IkProblem problem(model, {}, {}, settings, tasks);
            IkWorkspace ws(problem);
            std::vector<Eigen::Matrix3d> measured(tasks.size());
            auto load = [&](int f) {
                for (std::size_t k = 0; k < tasks.size(); ++k) measured[k] = g.at(rowOf(f), column[k]);
            };
            const Eigen::Matrix3Xd noMarkers(3, 0);
            const Eigen::VectorXd noTargets(0);
            load(0);
            solveIkFrame(problem, ws, noMarkers, noTargets, measured);  // assembles from the default pose, not timed
            std::vector<double> ours;
            std::vector<Eigen::VectorXd> oursQ;
            int unconverged = 0;
            for (int f = 1; f <= frames; ++f) {
                load(f);
                const auto t0 = Clock::now();
                const IkFrameResult& r = solveIkFrame(problem, ws, noMarkers, noTargets, measured);
                ours.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
                unconverged += !r.converged;
                if (f <= assemblerFrames) oursQ.push_back(r.q);
            }

            // Simbody's Assembler with OrientationSensors, as OpenSim's InverseKinematicsSolver sets it up.
            SimbodySystem sys(model);
            SimTK::State state = sys.updDefaultState();
            SimTK::Assembler assembler(sys.updSystem());
            assembler.setAccuracy(setup.accuracy);
            assembler.setSystemConstraintsWeight(SimTK::Infinity);
            auto* sensors = new SimTK::OrientationSensors();
            SimTK::Array_<SimTK::String> names;
            auto toSimTK = [](const Eigen::Matrix3d& R) {
                SimTK::Mat33 m;
                for (int i = 0; i < 3; ++i)
                    for (int j = 0; j < 3; ++j) m(i, j) = R(i, j);
                return SimTK::Rotation(m, true);
            };
            for (const auto& t : tasks) {
                const Imu& imu = model.imus[static_cast<std::size_t>(t.imu)];
                sensors->addOSensor(imu.name, sys.getMobilizedBodyIndex(imu.body), toSimTK(imu.X_BS.R), t.weight);
                names.push_back(imu.name);
            }
            assembler.adoptAssemblyGoal(sensors);
            sensors->defineObservationOrder(names);
            sys.restrictAssembler(assembler);
            assembler.initialize(state);
            SimTK::Array_<SimTK::Rotation> observations(static_cast<unsigned>(tasks.size()));
            auto loadAssembler = [&](int f) {
                load(f);
                for (std::size_t k = 0; k < tasks.size(); ++k) observations[static_cast<unsigned>(k)] = toSimTK(measured[k]);
                sensors->moveAllObservations(observations);
            };
            const bench::AssemblerRun baseline = bench::trackAssembler(assembler, sys, state, model, assemblerFrames, oursQ, loadAssembler);
            const bench::Stats a = bench::summarize(ours), b = bench::summarize(baseline.microseconds);
            std::printf("\nIMU IK, Rajagopal OpenSense, %zu IMUs, accuracy %g\n", tasks.size(), setup.accuracy);
            std::printf("  rtmsk      %6d frames  median %7.1f us  p99 %7.1f us  %8.0f frames/s  (%d not converged)\n", a.n, a.median,
                        a.p99, 1e6 / a.mean, unconverged);
            std::printf("  Assembler  %6d frames  median %7.1f us  p99 %7.1f us  %8.0f frames/s\n", b.n, b.median, b.p99, 1e6 / b.mean);
            std::printf("  speed-up (median) %.1fx, (mean) %.1fx; max |q_rtmsk - q_Assembler| %.3f deg\n", b.median / a.median,
                        b.mean / a.mean, baseline.maxDifferenceDeg);
            return 0;
        });
}
