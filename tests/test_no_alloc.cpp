// The real-time path allocates nothing: a counting global operator new
// watches solveIkFrame after the first (warm-up) frame, on the unconstrained
// gait2392 case and on the coupled Rajagopal case, exact and penalised; ID,
// the filter, and the live drivers' read path (decode, check, clock
// alignment) with a simulated camera system streaming to them.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include <unistd.h>

#include <thread>

#include "cases.hpp"
#include "plugins/host/clock_alignment.hpp"
#include "plugins/host/driver_host.hpp"
#include "plugins/host/sample_check.hpp"
#include "plugins/natnet/natnet_simulator.hpp"
#include "plugins/imu_udp/imu_simulator.hpp"
#include "plugins/qualisys/qtm_simulator.hpp"
#include "io/c3d_io.hpp"
#include "multibody/geometry_path.hpp"
#include "algorithm/static_optimization.hpp"
#include "signal/filters.hpp"
#include "tools/id_tool.hpp"
#include "tools/ik_tool.hpp"
#include "trial/marker_clusters.hpp"
#include "trial/gait_events.hpp"
#include "trial/ground_reaction_prediction.hpp"
#include "tools/imu_tool.hpp"
#include "algorithm/inverse_dynamics.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "test_support.hpp"

namespace {
std::atomic<long> gAllocations{0};
// A device simulator's thread stands for another machine: its allocations are not the engine's.
thread_local bool tNotCounted = false;
void count() {
    if (!tNotCounted) ++gAllocations;
}
}  // namespace

// Every heap allocation is counted: operator new here, and the C allocator
// below, which Eigen uses directly (it never calls operator new; GCC may also
// turn its malloc + memset into calloc).
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void* malloc(std::size_t n) {
    count();
    return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) {
    count();
    return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {
    count();
    return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t alignment, std::size_t n) {
    count();
    return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t n) {
    count();
    *out = __libc_memalign(alignment, n);
    return *out ? 0 : 12;  // ENOMEM
}
}
void* operator new(std::size_t n) {
    count();
    if (void* p = __libc_malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

using namespace rtmsk;
using namespace rtmsk::test;

namespace {

// robust: outlier rejection on, with a marker jumping 1 m, one at 1e300, and
// a frame whose every marker is 1 km off (a reset from the default pose).
long allocationsWhileSolving(const Case& c, double constraintWeight, bool robust = false) {
    const IkSetup setup = readIkSetup(data(c.setup));
    const Model model = loadOsimModel(data(c.model));
    const MarkerTrajectories trc = readTrc(setup.markerFile);
    IkTrialOptions options;
    options.tasks = setup.tasks;
    const IkTaskBinding bind = bindIkTrial(model, trc, options);
    IkSettings settings;
    settings.accuracy = setup.accuracy;
    settings.constraintWeight = constraintWeight;
    if (robust) settings.outlierMedianFactor = 10;
    const IkProblem problem(model, bind.markerTasks, bind.coordinateTasks, settings);
    IkWorkspace ws(problem);
    const auto nm = static_cast<Eigen::Index>(bind.markerTasks.size());
    Eigen::Matrix3Xd obs(3, nm);
    Eigen::VectorXd targets(static_cast<Eigen::Index>(bind.coordinateTasks.size()));
    for (std::size_t j = 0; j < bind.coordinateTasks.size(); ++j) targets[j] = model.coordinates[bind.coordinateTasks[j].coordinate].defaultValue;
    auto load = [&](int row) {
        for (Eigen::Index i = 0; i < nm; ++i) obs.col(i) = trc.xyz.block<1, 3>(row, 3 * bind.sourceMarker[i]).transpose();
    };
    load(0);
    solveIkFrame(problem, ws, obs, targets);  // warm-up
    const long before = gAllocations.load();
    int iterations = 0, outliers = 0, resets = 0;
    for (int row = 1; row < trc.getNumFrames(); ++row) {
        load(row);
        if (row % 7 == 0) obs.col(row % nm).setConstant(NAN);  // a dropped marker must not allocate either
        if (robust && row % 5 == 0) obs(0, (row + 1) % nm) += 1.0;
        if (robust && row % 11 == 0) obs.col((row + 2) % nm).setConstant(1e300);
        if (robust && row == 30) obs.array() += 900.0;
        const IkFrameResult& r = solveIkFrame(problem, ws, obs, targets);
        outliers += r.outliers;
        resets += r.reset;
        iterations += r.iterations;
    }
    const long allocations = gAllocations.load() - before;  // before any EXPECT: a failure message allocates
    EXPECT_GT(iterations, trc.getNumFrames());
    if (robust) {
        EXPECT_GT(outliers, trc.getNumFrames() / 8);  // the rejection path ran (1 m jumps every 5th frame)
        EXPECT_GE(resets, 1);                         // and the reset path
    }
    return allocations;
}

}  // namespace

TEST(NoAllocation, Gait2392PerFrame) { EXPECT_EQ(allocationsWhileSolving(kCaseJ, INFINITY), 0); }
TEST(NoAllocation, RajagopalExactCouplersPerFrame) { EXPECT_EQ(allocationsWhileSolving(kCaseL, INFINITY), 0); }
TEST(NoAllocation, Gait2392WithOutliersAndAResetPerFrame) { EXPECT_EQ(allocationsWhileSolving(kCaseJ, INFINITY, true), 0); }
TEST(NoAllocation, RajagopalPenaltyCouplersPerFrame) { EXPECT_EQ(allocationsWhileSolving(kCaseL, 10.0), 0); }
TEST(NoAllocation, CounterSeesAllocations) {
    const long before = gAllocations.load();
    auto* v = new std::vector<double>(100);
    delete v;
    EXPECT_GE(gAllocations.load() - before, 2);  // proves the counter is live, so zero above means zero
    // Eigen allocates with malloc, not operator new: the counter sees that too.
    const long beforeEigen = gAllocations.load();
    Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(100, 0.0, 1.0);
    EXPECT_GE(gAllocations.load() - beforeEigen, 1);
    EXPECT_DOUBLE_EQ(x.sum(), 50.0);
}

TEST(NoAllocation, RealtimeFilterPerSample) {
    RealtimeLowpass lp(23, 6.0);
    Eigen::VectorXd u = Eigen::VectorXd::Ones(23);
    lp.reset(u);
    lp.update(0.01, u);  // warm-up: first discretisation
    const long before = gAllocations.load();
    for (int i = 0; i < 1000; ++i) {
        u[i % 23] += 0.01;
        lp.update(i % 2 ? 0.01 : 0.0105, u);  // variable dt re-discretises every sample
    }
    EXPECT_EQ(gAllocations.load() - before, 0);
}

// Gap filling as acquisition runs it: OpenSimRT's seven markers hidden (the
// clusters placed by joints' centres, fitted on demand, the reference and
// the centres learnt first), and a jump; after one pass of the trial
// (warm-up), a second pass allocates nothing.
TEST(NoAllocation, GapFillingPerFrame) {
    const Model model = loadOsimModel(data(kCaseJ.model));
    const MarkerTrajectories truth = readTrc(data("opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1.trc"));
    MarkerTrajectories trc = truth;
    for (const char* n : {"R.ASIS", "R.Thigh.Rear", "L.Thigh.Rear", "R.Shank.Upper", "L.Shank.Upper", "R.Toe.Tip", "L.Toe.Tip"})
        for (int f = 0; f < trc.getNumFrames(); ++f)
            if (trc.time[f] >= 1.1 && trc.time[f] < 1.8) trc.xyz.block<1, 3>(f, 3 * trc.findMarker(n)).setConstant(NAN);
    const int heel = trc.findMarker("R.Heel");
    for (int f = 60; f < 64; ++f) trc.xyz(f, 3 * heel) += 0.2;  // a jump
    const GapFillProblem problem = makeGapFillProblem(bindMarkerClusters(model, trc.names), static_cast<int>(trc.names.size()), GapFillSettings{});
    GapFillData data(problem);
    Eigen::Matrix3Xd frame(3, static_cast<Eigen::Index>(trc.names.size()));
    std::vector<MarkerFill> status(trc.names.size());
    long before = 0;
    // Twenty passes: past the joint centres' 1,000 learning frames, the calibrated clusters are fitted only on demand.
    for (int pass = 0; pass < 20; ++pass) {
        if (pass == 1) before = gAllocations.load();
        double worst = 0;
        for (int f = 0; f < trc.getNumFrames(); ++f) {
            for (Eigen::Index m = 0; m < frame.cols(); ++m) frame.col(m) = trc.xyz.block<1, 3>(f, 3 * m).transpose();
            fillMarkerGaps(problem, data, pass * 10.0 + trc.time[f], frame, status.data());
            for (Eigen::Index m = 0; m < frame.cols(); ++m)
                if (status[static_cast<std::size_t>(m)] == MarkerFill::Filled && m != heel)
                    worst = std::max(worst, (frame.col(m) - truth.xyz.block<1, 3>(f, 3 * m).transpose()).norm());
        }
        EXPECT_LT(worst, 0.05) << "pass " << pass << ": a fill more than 5 cm off the marker that was there";
    }
    EXPECT_EQ(gAllocations.load() - before, 0);
    EXPECT_GT(data.getCounts().filled, 400u);
    // One marker hidden: its femur is placed in the first pass from the pelvis and tibia, both calibrated and fitted on
    // demand then; their fits must not overwrite the femur's own points (they share the scratch).
    MarkerTrajectories one = truth;
    const int rear = one.findMarker("R.Thigh.Rear");
    for (int f = 0; f < one.getNumFrames(); ++f)
        if (one.time[f] >= 1.1 && one.time[f] < 1.8) one.xyz.block<1, 3>(f, 3 * rear).setConstant(NAN);
    GapFillData oneData(problem);
    double worstOne = 0;
    for (int pass = 0; pass < 20; ++pass)
        for (int f = 0; f < one.getNumFrames(); ++f) {
            for (Eigen::Index m = 0; m < frame.cols(); ++m) frame.col(m) = one.xyz.block<1, 3>(f, 3 * m).transpose();
            fillMarkerGaps(problem, oneData, pass * 10.0 + one.time[f], frame, status.data());
            if (status[static_cast<std::size_t>(rear)] == MarkerFill::Filled)
                worstOne = std::max(worstOne, (frame.col(rear) - truth.xyz.block<1, 3>(f, 3 * rear).transpose()).norm());
        }
    EXPECT_LT(worstOne, 0.02) << "R.Thigh.Rear filled more than 2 cm off";
    EXPECT_GT(data.getCounts().jumps, 0u);
}

TEST(NoAllocation, InverseDynamicsPerFrame) {
    const Model model = loadOsimModel(data(kCaseJ.model));
    const Table ik = readTable(data(kCaseJ.opensim46Ik));
    const CoordinateTrajectories traj = prepareCoordinates(model, ik, 6.0, "caseJ");
    const ExternalLoadsSpec spec = readExternalLoads(data("opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1_grf.xml"));
    const ExternalLoads loads(&model, spec, readTable(spec.dataFile));
    InverseDynamicsData id(model);
    const int n = model.getNumCoordinates();
    Eigen::VectorXd q(n), qd(n), qdd(n), tau(n);
    std::vector<AppliedLoad> applied;
    auto frame = [&](double t) {
        traj.calc(model, t, q, qd, qdd);
        loads.calcLoads(t, applied);
        tau = calcInverseDynamics(model, id, q, qd, qdd, applied);
        EXPECT_EQ(id.getJointLoads().size(), model.joints.size());
    };
    frame(0.5);
    const long before = gAllocations.load();
    for (int i = 0; i < 100; ++i) frame(0.5 + 0.01 * i);
    const long perFrame = (gAllocations.load() - before) / 100;
    std::printf("inverse dynamics: %ld allocations per frame\n", perFrame);
    EXPECT_EQ(perFrame, 0);
}

// Every path's length and moment arms in every frame (gait2392: 92 muscles).
// IMU IK per frame: the tutorial's 8 sensors on the calibrated Rajagopal
// model (two exact patella couplers), a sensor dropping out now and then.
TEST(NoAllocation, OrientationIkPerFrame) {
    const Model model = loadOsimModel(data("opensim46/imu/Rajagopal2015_opensense_calibrated.osim"));
    const QuaternionTable table = readQuaternionTable(data("opensim-models/Tutorials/Inverese_Kinematics_with_IMUs/walking_orientations.sto"));
    const GroundOrientations g = toGroundOrientations(table, makeSensorToOpenSim({-M_PI / 2, 0, 0}));
    std::vector<OrientationTask> tasks;
    std::vector<std::size_t> column;
    for (std::size_t i = 0; i < model.imus.size(); ++i)
        for (std::size_t c = 0; c < g.sensors.size(); ++c)
            if (g.sensors[c] == model.imus[i].name) tasks.push_back({static_cast<int>(i), 1.0}), column.push_back(c);
    ASSERT_EQ(tasks.size(), 8u);
    const IkProblem problem(model, {}, {}, IkSettings{}, tasks);
    IkWorkspace ws(problem);
    const Eigen::Matrix3Xd noMarkers(3, 0);
    const Eigen::VectorXd noTargets(0);
    std::vector<Eigen::Matrix3d> measured(tasks.size());
    auto load = [&](Eigen::Index row) {
        for (std::size_t k = 0; k < tasks.size(); ++k) measured[k] = g.at(row, column[k]);
    };
    load(1050);
    solveIkFrame(problem, ws, noMarkers, noTargets, measured);  // warm-up
    const long before = gAllocations.load();
    int iterations = 0;
    for (Eigen::Index row = 1051; row < 1250; ++row) {
        load(row);
        if (row % 9 == 0) measured[static_cast<std::size_t>(row % 8)].setConstant(NAN);
        iterations += solveIkFrame(problem, ws, noMarkers, noTargets, measured).iterations;
    }
    const long allocations = gAllocations.load() - before;
    EXPECT_GT(iterations, 199);
    EXPECT_EQ(allocations, 0);
}

// Paths per frame: gait2392's 92 straight ones, and arm26's over its
// cylinders and ellipsoids (wrapping keeps its current path on the stack).
TEST(NoAllocation, MusclePathsPerFrame) {
    const std::string arm26 = "opensim-core/Applications/Analyze/tests/resources/arm26";
    for (const auto& [modelFile, ikFile] : {std::pair{std::string(kCaseJ.model), std::string(kCaseJ.opensim46Ik)},
                                            std::pair{arm26 + ".osim", arm26 + "_InverseKinematics.mot"}}) {
        const Model model = loadOsimModel(data(modelFile));
        ASSERT_FALSE(model.paths.empty());
        const Table ik = readTable(data(ikFile));
        const CoordinateTrajectories traj = prepareCoordinates(model, ik, 6.0, ikFile);
        KinematicsData k(model);
        const int n = model.getNumCoordinates();
        Eigen::VectorXd q(n), qd(n), qdd(n);
        Eigen::MatrixXd momentArms(n, static_cast<Eigen::Index>(model.paths.size()));
        Eigen::VectorXd lengths(static_cast<Eigen::Index>(model.paths.size()));
        auto frame = [&](double t) {
            traj.calc(model, t, q, qd, qdd);
            calcPositionKinematics(model, k, q, true);
            for (std::size_t p = 0; p < model.paths.size(); ++p)
                lengths[static_cast<Eigen::Index>(p)] =
                    calcPathLengthAndMomentArms(model, model.paths[p], k, q, momentArms.col(static_cast<Eigen::Index>(p)));
        };
        frame(0.2);
        const long before = gAllocations.load();
        for (int i = 0; i < 100; ++i) frame(0.2 + 0.007 * i);
        const long perFrame = (gAllocations.load() - before) / 100;
        std::printf("muscle paths of %s (%zu wrap objects): %ld allocations per frame\n", model.name.c_str(), model.wrapObjects.size(), perFrame);
        EXPECT_EQ(perFrame, 0) << modelFile;
        EXPECT_GT(lengths.minCoeff(), 0.0) << modelFile;
    }
}

// Static optimisation per frame: paths, muscle capacities, the dual Newton
// solve (gait2392, 92 muscles and 23 reserves, ID torques as the target).
TEST(NoAllocation, StaticOptimizationPerFrame) {
    const Model model = loadOsimModel(data(kCaseJ.model));
    const Table ik = readTable(data(kCaseJ.opensim46Ik));
    const CoordinateTrajectories traj = prepareCoordinates(model, ik, 6.0, "caseJ");
    std::vector<Actuator> reserves;
    for (int c = 0; c < model.getNumCoordinates(); ++c) {
        Actuator r;
        r.name = "reserve_" + model.coordinates[c].name;
        r.coordinate = c;
        r.optimalForce = c < 6 ? 100.0 : 1.0;
        reserves.push_back(r);
    }
    Actuator fx, mz;  // a point and a torque reserve, as residual actuator files have them
    fx.kind = Actuator::Kind::Point, fx.name = "FX", fx.body = model.findBody("pelvis"), fx.point = {-0.03, 0, 0}, fx.forceIsGlobal = true;
    mz.kind = Actuator::Kind::Torque, mz.name = "MZ", mz.body = model.findBody("pelvis"), mz.direction = Eigen::Vector3d::UnitZ(), mz.bodyB = 0;
    reserves.push_back(fx);
    reserves.push_back(mz);
    const StaticOptimizationProblem problem(model, reserves, {});
    StaticOptimizationWorkspace ws(problem);
    InverseDynamicsData id(model);
    const int n = model.getNumCoordinates();
    Eigen::VectorXd q(n), qd(n), qdd(n), x(problem.getNumActuators()), f(problem.getNumActuators());
    const std::vector<AppliedLoad> none;
    int unconverged = 0;
    auto frame = [&](double t) {
        traj.calc(model, t, q, qd, qdd);
        const Eigen::VectorXd& tau = calcInverseDynamics(model, id, q, qd, qdd, none);
        unconverged += solveStaticOptimization(problem, ws, q, qd, tau, x, f).converged ? 0 : 1;
    };
    frame(0.5);
    const long before = gAllocations.load();
    for (int i = 0; i < 100; ++i) frame(0.5 + 0.01 * i);
    const long perFrame = (gAllocations.load() - before) / 100;
    std::printf("static optimisation: %ld allocations per frame\n", perFrame);
    EXPECT_EQ(perFrame, 0);
    EXPECT_EQ(unconverged, 0);
}

// The C3D driver's per-frame plate computation reads strided rows of the
// analog matrix; they must be viewed, not copied into temporaries.
TEST(NoAllocation, C3dPlateSamplePerAnalogRow) {
    const C3dTrial trial = readC3d(data("opensim-core/OpenSim/Tests/shared/walking2.c3d"));
    ASSERT_FALSE(trial.plates.empty());
    double sum = 0;
    const long before = gAllocations.load();
    for (int s = 0; s < 1000; ++s) sum += calcPlateSample(trial.plates[0], trial.analog.row(s)).force.z();
    EXPECT_EQ(gAllocations.load() - before, 0);
    EXPECT_TRUE(std::isfinite(sum));
}

namespace {
// Serves `sim` from a thread the counter ignores, starts `plugin` with
// `config`, then reads `frames` samples after `warmUp` through what
// acquisition does per sample (driver read, ABI check, clock alignment) and
// counts allocations.
template <class Simulator>
long allocationsWhileStreaming(Simulator& sim, const std::string& plugin, const std::vector<std::pair<std::string, std::string>>& config) {
    struct Serving {
        std::atomic<bool> stop{false};
        std::thread thread;
        ~Serving() {
            stop = true;
            thread.join();
        }
    } serving;
    serving.thread = std::thread([&] {
        tNotCounted = true;
        sim.run(serving.stop);
    });
    plugins::DriverHost driver(std::string(PLUGIN_DIR) + "/" + plugin);
    for (const auto& [k, v] : config) driver.configure(k, v);
    const long beforeStart = gAllocations.load();
    const rtmsk_driver_info& info = driver.start();
    EXPECT_GT(gAllocations.load() - beforeStart, 0) << "the counter must see the plugin's own allocations (its start() allocates)";
    plugins::SampleCheck check(info.num_markers, info.num_plates, info.num_orientations);
    plugins::ClockAlignment clock;
    rtmsk_driver_sample s{};
    long before = 0;
    int got = 0;
    const int warmUp = 100, frames = 1000;
    for (int tries = 0; tries < 200 && got < warmUp + frames; ++tries) {
        if (got == warmUp) before = gAllocations.load();
        if (driver.read(s, 100'000'000) != RTMSK_READ_SAMPLE) continue;
        if (check.accept(s)) clock.update(s.device_time_s, s.arrival_ns);
        driver.getStatus();
        ++got;
        tries = 0;
    }
    const long allocations = gAllocations.load() - before;
    driver.stop();
    EXPECT_EQ(got, warmUp + frames);
    const char* status = driver.getStatus();
    std::printf("%s: %ld allocations over %d frames after %d of warm-up%s%s\n", plugin.c_str(), allocations, frames, warmUp, status ? "; " : "",
                status ? status : "");
    return allocations;
}
}  // namespace

TEST(NoAllocation, QualisysDriverReadPerFrame) {
    const C3dTrial trial = readC3d(data("opensim-core/OpenSim/Tests/shared/walking2.c3d"));
    qtm::SimulatorOptions o;
    o.port = 0;
    o.rate = 1000;
    for (const auto& option : std::vector<std::pair<std::string, std::string>>{{"force", "Force"}, {"udp_port", std::to_string(40000 + getpid() % 20000)}}) {
        qtm::Simulator sim(trial, o);
        EXPECT_EQ(allocationsWhileStreaming(sim, "rtmsk_driver_qualisys.so", {option, {"port", std::to_string(sim.getPort())}}), 0);
    }
}

TEST(NoAllocation, NatNetDriverReadPerFrame) {
    const C3dTrial trial = readC3d(data("opensim-core/OpenSim/Tests/shared/walking2.c3d"));
    for (const char* version : {"3.0", "4.1"}) {
        natnet::SimulatorOptions o;
        o.commandPort = 0;
        o.rate = 1000;
        o.version = version;
        natnet::Simulator sim(trial, o);
        EXPECT_EQ(allocationsWhileStreaming(sim, "rtmsk_driver_natnet.so", {{"connection", "unicast"}, {"command_port", std::to_string(sim.getCommandPort())}}), 0)
            << version;
    }
}

// Eight wireless IMUs with their own clocks (x-IMU3: ASCII and binary; NGIMU:
// OSC bundles), one dropping samples (so the status line changes while
// streaming): decoding, per-sensor alignment, slerp and the status are
// allocation-free.
TEST(NoAllocation, WirelessImuDriversReadPerFrame) {
    const QuaternionTable walk = readQuaternionTable(data("opensim-models/Tutorials/Inverese_Kinematics_with_IMUs/walking_orientations.sto"));
    using Protocol = plugins::ImuSimulatorOptions::Protocol;
    for (const auto& [protocol, plugin] : {std::pair{Protocol::XImu3, "rtmsk_driver_ximu3.so"}, std::pair{Protocol::Ngimu, "rtmsk_driver_ngimu.so"}}) {
        plugins::ImuSimulatorOptions o;
        o.protocol = protocol;
        for (std::size_t k = 0; k < walk.table.labels.size(); ++k) {
            const net::Fd probe = net::openUdp(net::resolve("127.0.0.1", 0));
            o.ports.push_back(net::getLocalPort(probe.get()));
        }
        o.speed = 10;
        o.asciiSensors = {1};
        o.dropEvery = 5;
        o.dropSensor = 2;
        o.phaseS = {0, 0, 0, 0, 0.0004};
        plugins::ImuSimulator sim(walk, o);
        EXPECT_EQ(allocationsWhileStreaming(sim, plugin, {{"sensors", sim.getSensorsOption()}, {"address", "127.0.0.1"}}), 0) << plugin;
    }
}


// Plate-free kinetics per frame, as a live stage would run it: ID without
// loads, the total, the feet's signals, the causal detector and the split.
TEST(NoAllocation, PlateFreeKineticsPerFrame) {
    const Model model = loadOsimModel(data(kCaseJ.model));
    const Table coordinates = readTable(data("opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1_ik.mot"));
    const CoordinateTrajectories traj = prepareCoordinates(model, coordinates, 6, "walk1");
    InverseDynamicsData id(model);
    LiveGroundReactions live(model, true);
    const int nq = model.getNumCoordinates();
    Eigen::VectorXd q(nq), qd(nq), qdd(nq);
    const std::vector<AppliedLoad> none;
    long before = 0;
    int changes = 0, last = -1;
    for (int pass = 0; pass < 3; ++pass) {
        if (pass == 1) before = gAllocations.load();
        for (double t = 0.5; t < 2.5; t += 1.0 / 60) {
            traj.calc(model, t, q, qd, qdd);
            calcInverseDynamics(model, id, q, qd, qdd, none);
            live.update(pass * 10 + t, id, qd);
            changes += live.getTracker().getStance(0) != last;
            last = live.getTracker().getStance(0);
        }
    }
    EXPECT_EQ(gAllocations.load() - before, 0);
    EXPECT_GT(changes, 6) << "the right foot's stance should change at its events";
}
