// End to end, live: `rtmsk run` streams from a simulated camera system over
// loopback through IK and ID of the generic Rajagopal 2016 model (its
// markers share 34 names with walking2.c3d, a Rajagopal-lab trial), with the
// lab's Z-up axes mapped to the model's Y-up. No frame may be dropped or
// lost, and the motion must be the walk: wrong axes or broken plates would
// put the pelvis somewhere else.
#include <gtest/gtest.h>

#include <atomic>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <thread>

#include "io/c3d_io.hpp"
#include "io/table_io.hpp"
#include "pipeline/config.hpp"
#include "pipeline/config_resolution.hpp"
#include "pipeline/registry.hpp"
#include "pipeline_support.hpp"
#include "trial/gait_events.hpp"
#include "plugins/natnet/natnet_simulator.hpp"
#include "plugins/qualisys/qtm_simulator.hpp"

namespace rtmsk {
namespace {

const char* kTrial = "opensim-core/OpenSim/Tests/shared/walking2.c3d";
const char* kModel = "opensim-models/Models/Rajagopal/Rajagopal2016.osim";
constexpr int kFrames = 500;  // 5 s at 100 Hz

template <class Simulator>
struct Serving {
    Simulator sim;
    std::atomic<bool> stop{false};
    std::thread thread;
    template <class Options>
    Serving(const C3dTrial& t, const Options& o) : sim(t, o), thread([this] { sim.run(stop); }) {}
    ~Serving() {
        stop = true;
        thread.join();
    }
};

std::string writeLiveConfig(const std::string& dir, const std::string& driver, const std::string& options, bool plates) {
    const std::string path = dir + "/pipeline.toml";
    std::ofstream(path) << "instance = \"live" << getpid() << driver << "\"\n[model]\nfile = \"" << test::data(kModel)
                        << "\"\n[ik]\nworkers = 2\naccuracy = 1e-5\n[driver]\nplugin = \"" << PLUGIN_DIR << "/rtmsk_driver_" << driver
                        << ".so\"\n[driver.options]\naxes = \"x,z,-y\"\nmax_frames = " << kFrames << "\n"
                        << options << "[loads]\nbodies = " << (plates ? "[\"calcn_r\", \"calcn_l\"]" : "[]")
                        << "\n[filter]\ncutoff_hz = 6\n[output]\ndirectory = \"" << dir << "/out\"\n";
    return path;
}

// The summary balances with nothing dropped or lost, every frame is in the
// marker errors, the frames with too few markers (the subject entering the
// volume) are flagged and left out of the motion, and in the others the
// pelvis walks at standing height.
void expectWalkThroughIkAndId(const std::string& dir, const test::RunResult& r) {
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const test::FrameAccount a = test::readAccount(r.output);
    EXPECT_EQ(a.acquired, static_cast<std::uint64_t>(kFrames)) << r.output;
    EXPECT_TRUE(a.balances()) << r.output;
    EXPECT_EQ(a.dropped, 0u) << r.output;
    EXPECT_EQ(a.lost, 0u) << r.output;
    EXPECT_EQ(a.recorded, static_cast<std::uint64_t>(kFrames)) << r.output;
    EXPECT_EQ(test::findCount(r.output, "device frames the driver reports lost \\(frame-number gaps, broken packets\\)"), 0u) << r.output;
    // Every frame in the marker errors; the motion only where the markers determine the model
    // (walking2 starts with the subject outside the volume).
    const Table errors = readTable(dir + "/out/ik_marker_errors.sto");
    ASSERT_EQ(errors.time.size(), kFrames);
    const int validColumn = errors.requireColumn("valid", "ik_marker_errors.sto");
    const auto valid = static_cast<Eigen::Index>(errors.data.col(validColumn).sum());
    EXPECT_EQ(static_cast<std::uint64_t>(kFrames - valid), test::findCount(r.output, "frames without a pose \\(fewer markers than ik.min_markers; flagged, NaN, not in the motion tables\\)"));
    const Table ik = readTable(dir + "/out/ik.mot");
    const Table tau = readTable(dir + "/out/tau.sto");
    const Table joints = readTable(dir + "/out/joint_loads.sto");
    ASSERT_EQ(ik.time.size(), valid);
    ASSERT_EQ(tau.time.size(), valid);
    ASSERT_EQ(joints.time.size(), valid);
    EXPECT_EQ(joints.labels.size(), 15u * 22u);  // Rajagopal 2016's 22 joints
    EXPECT_GE(joints.findColumn("walker_knee_r_on_tibia_r_in_tibia_r_mx"), 0) << "the knee adduction moment";
    EXPECT_GT(valid, 100);
    EXPECT_TRUE(tau.data.allFinite());
    const int tx = ik.findColumn("pelvis_tx"), ty = ik.findColumn("pelvis_ty");
    ASSERT_GE(tx, 0);
    ASSERT_GE(ty, 0);
    int walking = 0;
    double firstX = NAN, lastX = NAN;
    for (Eigen::Index k = 0; k < ik.time.size(); ++k) {
        ++walking;
        EXPECT_GT(ik.data(k, ty), 0.85) << "t " << ik.time[k];
        EXPECT_LT(ik.data(k, ty), 1.15) << "t " << ik.time[k];
        if (std::isnan(firstX)) firstX = ik.data(k, tx);
        lastX = ik.data(k, tx);
    }
    // 1.2 m/s over >= 0.4 s of the trial (100 frames at 250 Hz)
    EXPECT_GT(lastX - firstX, 0.4) << "the pelvis did not walk forwards";
    std::printf("%d walking frames, pelvis moved %.2f m forwards\n", walking, lastX - firstX);
}

TEST(LivePipeline, QtmSimulatorThroughIkAndIdOfRajagopalAt100HzWithNoDrops) {
    const std::string dir = test::tempDir("live_qtm");
    const C3dTrial trial = readC3d(test::data(kTrial));
    qtm::SimulatorOptions o;
    o.port = 0;
    o.rate = 100;
    Serving<qtm::Simulator> server(trial, o);
    const std::string config = writeLiveConfig(dir, "qualisys", "port = " + std::to_string(server.sim.getPort()) + "\n", true);
    const test::RunResult r = test::runPipeline(config);
    std::printf("%s\n", r.output.c_str());
    expectWalkThroughIkAndId(dir, r);
    EXPECT_NE(r.output.find("device clock:"), std::string::npos) << "a live run reports its device clock";
}

TEST(LivePipeline, NatNetSimulatorThroughIkAndIdOfRajagopalAt100HzWithNoDrops) {
    const std::string dir = test::tempDir("live_natnet");
    const C3dTrial trial = readC3d(test::data(kTrial));
    natnet::SimulatorOptions o;
    o.commandPort = 0;
    o.rate = 100;
    Serving<natnet::Simulator> server(trial, o);
    const std::string config = writeLiveConfig(
        dir, "natnet", "command_port = " + std::to_string(server.sim.getCommandPort()) + "\nconnection = \"unicast\"\n", true);
    const test::RunResult r = test::runPipeline(config);
    std::printf("%s\n", r.output.c_str());
    expectWalkThroughIkAndId(dir, r);
}

// walking2.c3d through `rtmsk run` (c3d-replay, as fast as it goes) into
// Rajagopal 2016 with the given [loads] section; the ID table.
Table runC3dThroughId(const std::string& name, const std::string& loads, int workers = 2, std::string* outDir = nullptr) {
    const std::string dir = test::tempDir(name);
    if (outDir) *outDir = dir + "/out";
    const std::string path = dir + "/pipeline.toml";
    std::ofstream(path) << "instance = \"" << name << getpid() << "\"\n[model]\nfile = \"" << test::data(kModel)
                        << "\"\n[ik]\nworkers = " << workers << "\naccuracy = 1e-5\n[driver]\nplugin = \"" << PLUGIN_DIR
                        << "/rtmsk_driver_c3d_replay.so\"\n[driver.options]\nfile = \"" << test::data(kTrial)
                        << "\"\naxes = \"x,z,-y\"\nspeed = \"0\"\n[loads]\n" << loads
                        << "[filter]\ncutoff_hz = 6\n[channels]\ncapacity = 4096\n[output]\ndirectory = \"" << dir << "/out\"\n";
    const test::RunResult r = test::runPipeline(path);
    EXPECT_EQ(r.exitCode, 0) << r.output;
    return readTable(dir + "/out/tau.sto");
}

// The plates' sign, by physics: through ID of the whole walking2 trial the
// vertical force the pelvis needs (pelvis_ty_force) is about body weight
// while no plate is loaded, and falls well below it while one carries the
// subject. A ground reaction applied with the wrong sign would raise it to
// about twice body weight instead.
TEST(LivePipeline, PlateLoadsHoldTheSubjectUpThroughInverseDynamics) {
    const Table tau = runC3dThroughId("plate_sign", "bodies = [\"calcn_r\", \"calcn_l\"]\n");
    const C3dTrial trial = readC3d(test::data(kTrial));
    const int ty = tau.findColumn("pelvis_ty_force");
    ASSERT_GE(ty, 0);
    std::vector<double> unloaded, loaded;
    for (Eigen::Index k = 0; k < tau.time.size(); ++k) {
        const int frame = static_cast<int>(std::lround(tau.time[k] * trial.pointRate));
        double vertical = 0, largest = 0;  // lab z is up in walking2
        for (const auto& plate : trial.plates) {
            const double z = calcPlateSample(plate, trial.analog.row(frame * trial.analogPerFrame)).force.z();
            vertical += z;
            largest = std::max(largest, std::abs(z));
        }
        if (largest < 50) unloaded.push_back(tau.data(k, ty));  // an idle plate reads 15-20 N of drift
        if (vertical > 500) loaded.push_back(tau.data(k, ty));
    }
    ASSERT_GT(unloaded.size(), 100u);
    ASSERT_GT(loaded.size(), 50u);
    const auto median = [](std::vector<double> v) {
        std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
        return v[v.size() / 2];
    };
    const double free = median(unloaded), supported = median(loaded);
    std::printf("pelvis_ty_force median: %.0f N with no plate loaded (%zu frames), %.0f N with > 500 N on the plates (%zu frames)\n", free,
                unloaded.size(), supported, loaded.size());
    EXPECT_GT(free, 500.0) << "with no plate loaded the pelvis carries about body weight";
    EXPECT_LT(supported, 0.5 * free) << "the plates' load must hold the subject up";
}

// Live plate contacts equal the offline ones within one analog sample:
// acquisition runs the plate contact detector over every analog sample the
// c3d-replay driver delivers (ABI 1.4), each at its own time, and the
// recorder's plate_events.sto holds each plate's last contact start and end;
// offline, detectPlateEvents runs over the C3D's analog rows. The issue asks
// one analog sample; the same detector over the same samples must agree to
// 1e-9 s, which the marker frames alone (one sample a frame, the ABI before
// 1.4: 0.19 ms off here, by interpolating between frames) would not.
TEST(LivePipeline, PlateContactsEqualTheOfflineOnesWithinOneAnalogSample) {
    std::string out;
    runC3dThroughId("plate_events", "bodies = [\"calcn_r\", \"calcn_l\"]\n", 2, &out);
    const Table live = readTable(out + "/plate_events.sto");
    const C3dTrial trial = readC3d(test::data(kTrial));
    const double analogRate = trial.pointRate * trial.analogPerFrame;
    ASSERT_GT(trial.analogPerFrame, 1);
    ASSERT_EQ(live.labels.size(), 2 * trial.plates.size());
    int compared = 0;
    double worst = 0, worstFrameOnly = 0;
    for (std::size_t p = 0; p < trial.plates.size(); ++p) {
        const Eigen::Index rows = trial.analog.rows();
        Eigen::VectorXd time(rows), vertical(rows);  // lab z is up in walking2
        for (Eigen::Index j = 0; j < rows; ++j)
            time[j] = trial.getFrameTime(0) + static_cast<double>(j) / analogRate,
            vertical[j] = calcPlateSample(trial.plates[p], trial.analog.row(j)).force.z();
        const std::vector<GaitEvent> offline = detectPlateEvents(time, vertical, static_cast<int>(p));
        // The same detector on one sample per marker frame: what live saw before 1.4.
        Eigen::VectorXd frameTime(trial.getNumFrames()), frameVertical(trial.getNumFrames());
        for (int f = 0; f < trial.getNumFrames(); ++f) frameTime[f] = time[f * trial.analogPerFrame], frameVertical[f] = vertical[f * trial.analogPerFrame];
        const std::vector<GaitEvent> frameOnly = detectPlateEvents(frameTime, frameVertical, static_cast<int>(p));
        ASSERT_EQ(frameOnly.size(), offline.size()) << "plate " << p + 1;
        // Live: every distinct value each column took.
        std::vector<double> liveTimes[2];
        for (int c = 0; c < 2; ++c)
            for (Eigen::Index k = 0; k < live.time.size(); ++k) {
                const double v = live.data(k, static_cast<Eigen::Index>(2 * p) + c);
                if (v != -1 && (liveTimes[c].empty() || liveTimes[c].back() != v)) liveTimes[c].push_back(v);  // -1: none yet
            }
        std::size_t next[2] = {0, 0};
        for (std::size_t e = 0; e < offline.size(); ++e) {
            const int c = offline[e].type == GaitEventType::HeelStrike ? 0 : 1;
            ASSERT_LT(next[c], liveTimes[c].size()) << "plate " << p + 1 << ": live lacks the " << toString(offline[e].type) << " at " << offline[e].time;
            const double error = std::abs(liveTimes[c][next[c]++] - offline[e].time);
            EXPECT_LE(error, 1e-9) << "plate " << p + 1 << ", " << toString(offline[e].type) << " at " << offline[e].time;
            worst = std::max(worst, error);
            worstFrameOnly = std::max(worstFrameOnly, std::abs(frameOnly[e].time - offline[e].time));
            ++compared;
        }
        EXPECT_EQ(next[0], liveTimes[0].size()) << "plate " << p + 1 << ": live has contact starts offline has not";
        EXPECT_EQ(next[1], liveTimes[1].size()) << "plate " << p + 1 << ": live has contact ends offline has not";
    }
    std::printf("%d plate contact events: live vs offline worst %.2e s (one analog sample: %.2e s); timed to the marker frames: %.2e s\n",
                compared, worst, 1 / analogRate, worstFrameOnly);
    EXPECT_GE(compared, 4);
    EXPECT_GT(worstFrameOnly, 1e-6) << "the frames alone must differ, or this test cannot tell whether the analog samples were used";
}

// loads.bodies = "auto" finds, from the kinematics alone, the feet that
// `rtmsk convert --model` finds from the markers (plate 1 right, plate 2
// left): with the same threshold the joint moments are the same, every frame.
// Without the threshold the idle plates' drift would go to whichever foot is
// nearest, so the threshold is what makes the two comparable. One IK worker:
// the same warm starts in both runs, so the same motion.
TEST(LivePipeline, AutoPlateBodiesFindTheFeet) {
    const Table named = runC3dThroughId("plates_named", "bodies = [\"calcn_r\", \"calcn_l\"]\nmin_load_n = 20\n", 1);
    const Table found = runC3dThroughId("plates_auto", "bodies = \"auto\"\nmin_load_n = 20\n", 1);
    ASSERT_EQ(named.time.size(), found.time.size());
    ASSERT_GT(named.time.size(), 400);  // the frames with a pose (walking2 starts with the subject outside the volume)
    const double worst = (named.data - found.data).cwiseAbs().maxCoeff(), largest = named.data.cwiseAbs().maxCoeff();
    std::printf("auto vs named plate bodies: worst tau difference %.2e (largest %.0f) over %ld frames\n", worst, largest,
                static_cast<long>(named.time.size()));
    EXPECT_LT(worst, 1e-9 * largest);
}

// With a replay's ExternalLoads, loads.bodies comes from it: the user does not repeat it.
TEST(LivePipeline, ExternalLoadsGiveThePlateBodies) {
    const std::string dir = test::tempDir("loads_from_xml");
    std::ofstream(dir + "/p.toml") << "[model]\nfile = \"m.osim\"\n[driver]\nplugin = \"x.so\"\n[driver.options]\nexternal_loads = \""
                                   << test::data("opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1_grf.xml") << "\"\n";
    pipeline::PipelineConfig c = pipeline::readPipelineConfig(dir + "/p.toml");
    EXPECT_TRUE(c.loads.bodies.empty());  // not the parser's business
    pipeline::resolvePipelineConfig(c, PLUGIN_DIR);
    EXPECT_EQ(c.loads.bodies, (std::vector<std::string>{"calcn_r", "calcn_l"}));
    EXPECT_FALSE(c.loads.autoBodies);
}

// A process spins longer before it sleeps on a core of its own (pinned to
// an isolated CPU) than on a shared one; realtime.spin_us decides when set.
TEST(LivePipeline, SpinBudgetsFollowTheCore) {
    pipeline::PipelineConfig c;
    EXPECT_EQ(pipeline::getSpinBudgetNs(c, -1, {}), shm::kSharedCoreSpinNs);     // not pinned
    EXPECT_EQ(pipeline::getSpinBudgetNs(c, 3, {2}), shm::kSharedCoreSpinNs);     // pinned, shared core
    EXPECT_EQ(pipeline::getSpinBudgetNs(c, 3, {2, 3}), shm::kOwnCoreSpinNs);     // pinned, isolated core
    EXPECT_GT(shm::kOwnCoreSpinNs, shm::kSharedCoreSpinNs);
    c.realtime.spinUs = 10;
    EXPECT_EQ(pipeline::getSpinBudgetNs(c, 3, {2, 3}), 10000u);
    c.realtime.spinUs = 0;
    EXPECT_EQ(pipeline::getSpinBudgetNs(c, -1, {}), 0u);
}

// realtime.fifo_priority grades the priorities along the path: each stage
// above the one before it, the recorder (off the critical path) below all.
TEST(LivePipeline, FifoPrioritiesAreGradedAlongThePath) {
    pipeline::PipelineConfig c;
    for (const auto& spec : pipeline::getStageRegistry()) EXPECT_EQ(pipeline::getFifoPriority(c, spec), 0) << spec.role;  // off
    c.realtime.fifoPriority = 50;
    int previous = 0;
    for (const auto& spec : pipeline::getStageRegistry()) {
        const int p = pipeline::getFifoPriority(c, spec);
        if (!spec.output) {
            EXPECT_EQ(p, 49) << spec.role;
            continue;
        }
        EXPECT_GT(p, previous) << spec.role;
        EXPECT_LE(p, 99);
        previous = p;
    }
    // A chain runs at its highest stage's priority: the fused process at dynamics', above the filter's.
    c.layout.chains = pipeline::getNamedLayout("fused", c);
    for (const pipeline::ProcessSpec& p : pipeline::getProcessLayout(c))
        if (p.stages.size() > 1) {
            EXPECT_EQ(p.getName(), "sequencer+filter+dynamics");
            EXPECT_EQ(pipeline::getFifoPriority(c, p), pipeline::getFifoPriority(c, pipeline::findStage("dynamics")));
            EXPECT_GT(pipeline::getFifoPriority(c, p), pipeline::getFifoPriority(c, pipeline::findStage("filter")));
        }
    c.realtime.fifoPriority = 99;
    EXPECT_EQ(pipeline::getFifoPriority(c, pipeline::getSourceStage()), 99);  // capped
}

}  // namespace
}  // namespace rtmsk
