#include "pipeline/supervisor.hpp"

#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/statvfs.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <vector>

#include "algorithm/inverse_dynamics.hpp"
#include "common/error.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "pipeline/recording.hpp"
#include "pipeline/registry.hpp"
#include "plugins/host/driver_host.hpp"
#include "plugins/host/sample_check.hpp"
#include "shm/baton.hpp"
#include "shm/broadcast_ring.hpp"
#include "shm/latest_value.hpp"
#include "shm/spsc_ring.hpp"
#include "shm/work_queue.hpp"
#include "trial/imu_placement.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

namespace {

std::atomic<int> gSignal{0};
void onSignal(int s) { gSignal.store(s); }


// What the driver delivers, asked of it once before anything is sized. The
// acquisition stage later checks that the driver still delivers the same.
struct DriverShape {
    std::vector<std::string> markers;
    std::uint32_t plates = 0;
    std::vector<std::string> orientations;
};

DriverShape probeDriver(const PipelineConfig& c) {
    plugins::DriverHost driver(c.driverPlugin);
    for (const auto& [k, v] : c.driverOptions) driver.configure(k, v);
    const rtmsk_driver_info& info = driver.start();
    const auto refuse = [&](const std::string& why) { return Error("driver plugin " + c.driverPlugin + ": " + why); };
    if (info.num_markers > kMaxMarkers)
        throw refuse("reports " + std::to_string(info.num_markers) + " markers, more than it can deliver (at most " +
                     std::to_string(kMaxMarkers) + ")");
    if (info.num_plates > kMaxPlates)
        throw refuse("reports " + std::to_string(info.num_plates) + " force plates, more than any lab has (at most " +
                     std::to_string(kMaxPlates) + ")");
    DriverShape shape;
    std::set<std::string> seen;
    for (std::uint32_t i = 0; i < info.num_markers; ++i) {
        const char* name = info.marker_names[i];
        if (!name || !*name) throw refuse("marker " + std::to_string(i) + " of " + std::to_string(info.num_markers) + " has no name");
        if (!seen.insert(name).second) throw refuse("names marker '" + std::string(name) + "' twice");
        shape.markers.emplace_back(name);
    }
    shape.plates = info.num_plates;
    if (info.num_orientations > kMaxOrientations)
        throw refuse("reports " + std::to_string(info.num_orientations) + " orientations, more than it can deliver (at most " +
                     std::to_string(kMaxOrientations) + ")");
    for (const auto& name : driver.getOrientationNames()) {
        if (name.empty()) throw refuse("an orientation of " + std::to_string(info.num_orientations) + " has no name");
        if (!seen.insert(name).second) throw refuse("names '" + name + "' twice");
        shape.orientations.push_back(name);
    }
    if (shape.markers.empty() && shape.orientations.empty()) throw refuse("delivers neither markers nor orientations");
    if (!c.autoPlateBodies && shape.plates != c.plateBodies.size())
        throw refuse("reports " + std::to_string(shape.plates) + " force plates but loads.bodies in " + c.file + " names " +
                     std::to_string(c.plateBodies.size()) + " bodies");
    driver.stop();
    return shape;
}

// The static phase (imu.calibrate_frames): the driver's first samples, each
// sensor's orientations averaged (eigenvector mean) and placed on the model
// as OpenSense's IMUPlacer does; the calibrated model is written to the
// output folder and becomes the model of every stage. Reports the spread.
std::string calibrateImus(const PipelineConfig& c, const Model& model, bool quiet) {
    plugins::DriverHost driver(c.driverPlugin);
    for (const auto& [k, v] : c.driverOptions) driver.configure(k, v);
    const rtmsk_driver_info& info = driver.start();
    const std::vector<std::string> sensors = driver.getOrientationNames();
    if (sensors.empty()) throw Error(c.file + ": 'imu.calibrate_frames': driver plugin " + c.driverPlugin + " delivers no orientations");
    plugins::SampleCheck check(info.num_markers, info.num_plates, info.num_orientations);
    std::vector<std::vector<Eigen::Quaterniond>> samples(sensors.size());
    rtmsk_driver_sample sample{};
    int frames = 0;
    const std::uint64_t deadline = monotonicNanos() + static_cast<std::uint64_t>(1e9 * (10.0 + c.imuCalibrateFrames / std::max(1.0, info.nominal_rate_hz)));
    while (frames < c.imuCalibrateFrames) {
        if (monotonicNanos() > deadline)
            throw Error(c.file + ": 'imu.calibrate_frames': only " + std::to_string(frames) + " of " + std::to_string(c.imuCalibrateFrames) +
                        " static samples arrived from " + c.driverPlugin);
        const int rc = driver.read(sample, 100'000'000);
        if (rc == RTMSK_READ_END) break;
        if (rc != RTMSK_READ_SAMPLE || !check.accept(sample)) continue;
        for (std::size_t k = 0; k < sensors.size(); ++k) {
            const double* q = check.getOrientations() + 4 * k;
            if (!std::isnan(q[0])) samples[k].emplace_back(q[0], q[1], q[2], q[3]);
        }
        ++frames;
    }
    driver.stop();
    if (frames == 0) throw Error(c.file + ": 'imu.calibrate_frames': the driver delivered no sample to calibrate from");
    const Eigen::Matrix3d R_GW = makeSensorToOpenSim({c.imuSensorToOpenSim[0], c.imuSensorToOpenSim[1], c.imuSensorToOpenSim[2]});
    std::vector<Eigen::Matrix3d> mean(sensors.size(), Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN()));
    std::string spreads;
    double worst = 0;
    for (std::size_t k = 0; k < sensors.size(); ++k) {
        if (samples[k].empty()) continue;  // placeImus names a sensor it needs without data
        double spread = 0;
        mean[k] = R_GW * calcQuaternionMean(samples[k], &spread).toRotationMatrix();
        worst = std::max(worst, spread);
        char item[96];
        std::snprintf(item, sizeof item, " %s %.2f", sensors[k].c_str(), spread * 180 / M_PI);
        spreads += item;
    }
    const ImuPlacerResult placed = placeImus(model, sensors, mean, c.imuBase, c.imuHeadingAxis);
    const std::string file = (std::filesystem::path(c.outputDirectory) / "calibrated_model.osim").string();
    writeCalibratedModel(c.modelFile, placed.imus, model, file);
    if (!quiet) {
        std::fprintf(stderr, "rtmsk run: IMU calibration from %d static samples: %zu IMUs placed", frames, placed.imus.size());
        if (!c.imuBase.empty()) std::fprintf(stderr, ", heading correction %.2f deg", placed.headingCorrection * 180 / M_PI);
        std::fprintf(stderr, "; spread (largest angle from each sensor's mean, deg):%s; wrote %s\n", spreads.c_str(), file.c_str());
        if (worst > 5 * M_PI / 180)
            std::fprintf(stderr, "rtmsk run: warning: an IMU moved %.1f deg during the static phase; the calibration may be poor\n", worst * 180 / M_PI);
    }
    return file;
}

// The labels and sizes of every frame: from the model and the driver.
Labels makeLabels(const PipelineConfig& c, bool quiet) {
    std::string modelFile = c.modelFile;
    if (c.imuCalibrateFrames > 0) modelFile = calibrateImus(c, loadOsimModel(c.modelFile), quiet);
    const Model model = loadOsimModel(modelFile);
    const DriverShape driver = probeDriver(c);
    Labels l;
    l.modelName = model.name;
    l.modelFile = modelFile;
    const std::vector<std::string> forces = getGeneralizedForceLabels(model);
    for (std::size_t i = 0; i < model.coordinates.size(); ++i) {
        const auto type = model.coordinates[i].motionType;
        l.coordinates.push_back(model.coordinates[i].name);
        l.coordinateUnits.push_back(type == MotionType::Translational ? "m" : type == MotionType::Rotational ? "rad" : "-");
        l.forces.push_back(forces[i]);
        l.forceUnits.push_back(type == MotionType::Rotational ? "N m" : "N");  // as the labels: _moment or _force
    }
    for (const Joint& joint : model.joints) {
        l.joints.push_back(joint.name);
        l.jointParent.push_back(joint.parentBody > 0 ? model.bodies[static_cast<std::size_t>(joint.parentBody)].joint : -1);
    }
    for (const auto& t : bindDriverMarkers(c, model, driver.markers).markerTasks) l.markers.push_back(model.markers[static_cast<std::size_t>(t.marker)].name);
    l.orientations = bindDriverOrientations(c, model, driver.orientations).names;
    for (const auto& b : c.plateBodies) {
        if (model.findBody(b) < 0) throw Error(c.file + ": 'loads.bodies': the model has no body '" + b + "'");
        l.plateBodies.push_back(b);
    }
    if (c.autoPlateBodies) l.plateBodies.assign(driver.plates, kAutoPlateBody);
    // Refused here, by name, before any stage starts: a muscle the solver cannot model.
    if (c.musclesEnabled) l.actuators = makeMuscleProblem(c, model).getActuatorNames();
    for (const char* s : kStampNames) l.stamps.emplace_back(s);
    return l;
}

// Every segment of one run, created here and living as long as the
// supervisor, so a crashing stage never takes a channel down with it.
struct Segments {
    std::vector<WorkQueue<FrameHeader>> queues;
    std::vector<SpscRing<FrameHeader>> rings;
    std::vector<BroadcastRing<FrameHeader>> broadcasts;
    std::vector<LatestValue<StageStats>> stats;
    std::optional<LatestValue<PipelineInfo>> info;
    std::optional<LatestValue<std::uint64_t>> ikDoorbell;
    std::optional<Baton> chainBaton;  // a chain handed over between several workers (isHandedOver)

    // Only what this run created: a name another run or user holds is never removed.
    void unlinkAll() {
        if (ikDoorbell) ikDoorbell->updSegment().unlink();
        if (chainBaton) chainBaton->updSegment().unlink();
        for (auto& q : queues) q.updSegment().unlink();
        for (auto& r : rings) r.updSegment().unlink();
        for (auto& b : broadcasts) b.updSegment().unlink();
        for (auto& st : stats) st.updSegment().unlink();
        if (info) info->updSegment().unlink();
    }
};

// An instance whose stages still run (their supervisor was killed) is busy:
// a second run would share their channels and files.
void refuseLiveStages(const PipelineConfig& c) {
    for (const StageSpec& spec : getStageRegistry())
        for (int i = 0; i < (spec.perWorker ? kMaxIkWorkers : 1); ++i) {  // an old run may have had more workers
            StageStats s{};
            try {
                auto slot = LatestValue<StageStats>::attach(c.instance, getStatsChannelName(spec, i));
                slot.read(s);
            } catch (const std::exception&) {
                continue;  // no such segment: nothing of an old run
            }
            if (isStageProcessAlive(s))
                throw Error("instance '" + c.instance + "' is still in use: stage " + spec.role + (spec.perWorker ? " " + std::to_string(i) : "") +
                            " (pid " + std::to_string(s.pid) + ") of an earlier run is running. Wait for it to finish, stop it (kill " +
                            std::to_string(s.pid) + "), or choose another `instance`");
        }
}

// A "<key>: <n> kB" line of /proc/meminfo, in bytes; 0 if absent.
std::uint64_t readMemInfoBytes(const std::string& key) {
    std::ifstream in("/proc/meminfo");
    std::string line;
    while (std::getline(in, line))
        if (line.compare(0, key.size(), key) == 0) return std::strtoull(line.c_str() + key.size(), nullptr, 10) * 1024;
    return 0;
}

// The segments' size, refused before anything is created when the machine
// cannot hold it (tmpfs would otherwise fail page by page, or the OOM killer).
void checkMemory(const PipelineConfig& c, const FrameCounts& counts) {
    std::uint64_t need = 0;
    for (const ChannelSpec& spec : kChannels) {
        if (!isChannelUsed(spec, c)) continue;
        const std::uint64_t frame = FrameLayout::make(counts, spec.fields).frameBytes;
        // Header page, control block and slots (a cache line of slot head at most, then the frame).
        need += countInstances(spec, c) *
                (8192 + std::uint64_t{getChannelCapacity(spec, c.channelCapacity)} * (64 + roundUpToCacheLine(frame)));
    }
    struct statvfs fs{};
    const std::uint64_t shmFree = statvfs("/dev/shm", &fs) == 0 ? std::uint64_t{fs.f_bavail} * fs.f_frsize : 0;
    const std::uint64_t available = readMemInfoBytes("MemAvailable:");
    const std::uint64_t limit = std::min(shmFree ? shmFree : available, available ? available : shmFree);
    if (limit && need > limit / 10 * 8)
        throw Error(c.file + ": 'channels.capacity' = " + std::to_string(c.channelCapacity) + " needs " + std::to_string(need >> 20) +
                    " MiB of shared memory, more than this machine can spare (" + std::to_string(shmFree >> 20) + " MiB free in /dev/shm, " +
                    std::to_string(available >> 20) + " MiB available): choose a smaller capacity");
}

void createChannels(const PipelineConfig& c, const FrameCounts& counts, Segments& out) {
    for (const ChannelSpec& spec : kChannels) {
        if (!isChannelUsed(spec, c)) continue;
        const std::uint32_t bytes = FrameLayout::make(counts, spec.fields).frameBytes,
                            capacity = getChannelCapacity(spec, c.channelCapacity);
        for (int w = 0; w < countInstances(spec, c); ++w) {
            const std::string name = getChannelName(spec, w);
            switch (spec.kind) {
                case ChannelKind::WorkQueue: out.queues.push_back(WorkQueue<FrameHeader>::create(c.instance, name, capacity, bytes)); break;
                case ChannelKind::Spsc: out.rings.push_back(SpscRing<FrameHeader>::create(c.instance, name, capacity, bytes)); break;
                case ChannelKind::Broadcast: out.broadcasts.push_back(BroadcastRing<FrameHeader>::create(c.instance, name, capacity, bytes)); break;
                case ChannelKind::LatestValue:
                case ChannelKind::Baton: throw Error("channel " + name + ": " + toString(spec.kind) + " channels carry no frames");
            }
        }
    }
    out.ikDoorbell.emplace(LatestValue<std::uint64_t>::create(c.instance, channel::kIkDoorbell));
    for (const ProcessSpec& process : getProcessLayout(c))
        if (isHandedOver(process, c))
            out.chainBaton.emplace(Baton::create(c.instance, channel::kChainBaton, getHandoverStateBytes(process)));
}

void publishInfo(const PipelineConfig& c, const Labels& labels, Segments& out) {
    const std::vector<std::uint64_t> words = encodePipelineInfo(labels, makeChannelLayout(channel::kOutput, labels.getCounts()), monotonicNanos());
    const auto bytes = static_cast<std::uint32_t>(8 * words.size());
    const auto aligned = allocateSized<PipelineInfo>(bytes);
    std::memcpy(static_cast<void*>(aligned.get()), words.data(), bytes);
    out.info.emplace(LatestValue<PipelineInfo>::create(c.instance, channel::kInfo, bytes));
    out.info->write(aligned[0]);
}

// One process of the run (a stage, or a chain of them: layout.processes).
struct Child {
    ProcessSpec process;
    int index;  // instance of a per-worker stage, else -1
    int cpu;
    std::vector<std::size_t> statsSlots;  // into Segments::stats, one per stage of the process
    pid_t pid = -1;
    std::uint64_t startedNs = 0;
    int quickDeaths = 0;  // deaths in a row within kQuickDeathNs of starting
    bool finished = false, killed = false, stallReported = false;
    const StageSpec& getHead() const { return process.getHead(); }
    bool isSource() const { return !getHead().input; }
    bool hasSink() const { return !process.stages.back()->output; }
    std::string getName() const { return process.getName() + (getHead().perWorker ? " " + std::to_string(index) : std::string()); }
};

pid_t spawn(const PipelineConfig& c, const Child& ch, bool& fifoWarned) {
    const pid_t pid = fork();
    if (pid < 0) throw Error(std::string("fork failed: ") + std::strerror(errno));
    if (pid == 0) {
        if (ch.cpu >= 0) {
            cpu_set_t set;
            CPU_ZERO(&set);
            CPU_SET(ch.cpu, &set);
            sched_setaffinity(0, sizeof set, &set);
        }
        if (const int priority = getFifoPriority(c, ch.process); priority > 0) {
            sched_param p{};
            p.sched_priority = priority;
            sched_setscheduler(0, SCHED_FIFO, &p);  // failure is reported by the supervisor
        }
        // The stop signal waits (blocked, inherited through exec) until the
        // stage has its handler: a stage restarted just as a stop begins must
        // drain like the others, not die half-started.
        sigset_t term;
        sigemptyset(&term);
        sigaddset(&term, SIGTERM);
        sigprocmask(SIG_BLOCK, &term, nullptr);
        const std::string index = std::to_string(ch.index), supervisor = std::to_string(getppid());
        const std::string name = ch.process.getName();
        execl("/proc/self/exe", "rtmsk", "__stage", name.c_str(), c.file.c_str(), index.c_str(), supervisor.c_str(), static_cast<char*>(nullptr));
        _exit(127);
    }
    if (const int priority = getFifoPriority(c, ch.process); priority > 0 && !fifoWarned) {
        sched_param p{};
        p.sched_priority = priority;
        if (sched_setscheduler(pid, SCHED_FIFO, &p) != 0) {
            std::fprintf(stderr, "rtmsk run: warning: SCHED_FIFO priority %d not permitted (%s); stages run with normal scheduling\n",
                         priority, std::strerror(errno));
            fifoWarned = true;
        }
    }
    return pid;
}

// A stage of a handed-over chain after IK, in a worker's process other than
// worker 0's: the same stage as worker 0's (one statistics slot, counted once).
bool isSharedWithWorkerZero(const Child& ch, const StageSpec& spec, const PipelineConfig& c) {
    return ch.index > 0 && !spec.perWorker && isHandedOver(ch.process, c);
}

// A stage that reads a broadcast ring must be attached before the first frame exists.
bool mustBeReadyFirst(const StageSpec& s) { return s.input && findChannel(s.input).kind == ChannelKind::Broadcast; }

}  // namespace

RunSummary runPipeline(const PipelineConfig& c, bool quiet) {
    refuseLiveStages(c);
    const Labels labels = makeLabels(c, quiet);
    checkMemory(c, labels.getCounts());
    if (c.lockMemory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
        std::fprintf(stderr, "rtmsk run: warning: mlockall not permitted (%s)\n", std::strerror(errno));
    Segments segments;
    std::vector<Child> children;
    try {
        createChannels(c, labels.getCounts(), segments);
        publishInfo(c, labels, segments);
        for (const ProcessSpec& process : getProcessLayout(c))
            for (int i = 0; i < countInstances(process.getHead(), c); ++i) {
                Child child{process, process.getHead().perWorker ? i : -1, process.getCpu(c, i), {}};
                for (std::size_t k = 0; k < process.stages.size(); ++k) {
                    const StageSpec& spec = *process.stages[k];
                    // Handed over, the stages after IK are one each, whichever worker runs them: worker 0's slots.
                    if (isSharedWithWorkerZero(child, spec, c)) {
                        child.statsSlots.push_back(
                            children[children.size() - static_cast<std::size_t>(i)].statsSlots[k]);  // pushed i children ago
                        continue;
                    }
                    child.statsSlots.push_back(segments.stats.size());
                    segments.stats.push_back(LatestValue<StageStats>::create(c.instance, getStatsChannelName(spec, i)));
                }
                children.push_back(std::move(child));
            }
    } catch (...) {
        segments.unlinkAll();
        throw;
    }

    // The supervisor created every stage's statistics slot and keeps it mapped.
    const auto statsOf = [&](std::size_t slot) {
        StageStats st{};
        segments.stats[slot].read(st);
        return st;
    };
    struct sigaction sa{};
    sa.sa_handler = onSignal;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    bool fifoWarned = false;
    RunSummary summary;
    // Downstream first, the source last, once every broadcast reader is attached.
    for (auto it = children.rbegin(); it != children.rend(); ++it) {
        if (it->isSource()) {
            const auto deadline = monotonicNanos() + 10'000'000'000ull;
            for (const Child& ch : children)
                for (std::size_t k = 0; k < ch.process.stages.size(); ++k)
                    if (mustBeReadyFirst(*ch.process.stages[k]))
                        while (statsOf(ch.statsSlots[k]).heartbeatNs == 0 && monotonicNanos() < deadline) usleep(1000);
        }
        it->pid = spawn(c, *it, fifoWarned);
        it->startedNs = monotonicNanos();
    }
    if (!quiet)
        std::fprintf(stderr,
                     "rtmsk run: instance '%s', %d IK worker(s), %zu processes (layout %s); frames sized for %zu coordinates, %zu marker tasks, "
                     "%zu orientation tasks, %d plates, %zu joints\n",
                     c.instance.c_str(), c.ikWorkers, children.size(), c.layoutName.c_str(), labels.coordinates.size(), labels.markers.size(), labels.orientations.size(),
                     labels.getNumPlates(), labels.joints.size());

    // A stop tells every stage at once; each drains what reaches it (the
    // source ends the stream, the others finish once their input is empty
    // and everything upstream has finished). A source that does not stop in
    // kSourceStopNs (a driver read() that never returns) is killed, which the
    // rest drain past; anything left after kStopNs is killed.
    constexpr std::uint64_t kSourceStopNs = 2'000'000'000ull, kStopNs = 6'000'000'000ull, kStallNs = 1'000'000'000ull;
    bool stopping = false, failed = false, timedOut = false, recorderDied = false;
    std::string failure;
    std::vector<std::string> stalls;
    std::uint64_t stopStartNs = 0, nextHeartbeatCheckNs = 0;
    // A worker stopped (SIGSTOP, a debugger) while it holds the chain's baton
    // would hold every frame up until it resumes: after ik.deadline_ms it is
    // killed, as if it had crashed there (reclaimed, restarted, the filter afresh).
    pid_t stoppedHolder = 0;
    std::uint64_t stoppedHolderSinceNs = 0;
    const auto beginStop = [&] {
        if (stopping) return;
        stopping = true;
        stopStartNs = monotonicNanos();
        for (auto& ch : children)
            if (!ch.finished && ch.pid > 0) kill(ch.pid, SIGTERM);
    };
    const auto isLive = [](const Child& ch) { return !ch.finished && ch.pid > 0; };
    for (;;) {
        if (gSignal.load()) beginStop();
        const std::uint64_t now = monotonicNanos();
        if (stopping) {
            for (auto& ch : children) {
                const bool late = (ch.isSource() && now - stopStartNs > kSourceStopNs) || now - stopStartNs > kStopNs;
                if (isLive(ch) && late && !ch.killed) {
                    std::fprintf(stderr, "rtmsk run: %s did not stop within %.0f s; killing it\n", ch.getName().c_str(),
                                 (now - stopStartNs) * 1e-9);
                    kill(ch.pid, SIGCONT);  // a frozen stage must not ignore the kill
                    kill(ch.pid, SIGKILL);
                    ch.killed = true;
                    timedOut = true;
                }
            }
        }
        if (segments.chainBaton && !stopping) {
            const pid_t holder = segments.chainBaton->getHolder();
            if (holder <= 0 || !isProcessStopped(holder)) {
                stoppedHolder = 0;
            } else if (holder != stoppedHolder) {
                stoppedHolder = holder, stoppedHolderSinceNs = now;
            } else if (now - stoppedHolderSinceNs > static_cast<std::uint64_t>(c.ikDeadlineMs * 1e6)) {
                for (const Child& ch : children)
                    if (ch.pid == holder && isLive(ch)) {  // only a process of this run, never a pid the segment merely names
                        std::fprintf(stderr,
                                     "rtmsk run: %s was stopped for %.0f ms holding the stages after IK; killing it so that the other "
                                     "workers take them over\n",
                                     ch.getName().c_str(), (now - stoppedHolderSinceNs) * 1e-6);
                        kill(holder, SIGKILL);
                    }
                stoppedHolder = 0;
            }
        }
        // A stage whose heartbeat stops (a driver read() that hangs, a frozen
        // worker) is named once; `rtmsk top` shows the same age.
        if (now > nextHeartbeatCheckNs) {
            nextHeartbeatCheckNs = now + 200'000'000ull;
            for (auto& ch : children) {
                if (!isLive(ch)) continue;
                const StageStats st = statsOf(ch.statsSlots.front());  // the head waits; the rest of a chain beats when it steps them
                const bool stalled = st.heartbeatNs && !st.done && now > st.heartbeatNs && now - st.heartbeatNs > kStallNs;
                if (stalled && !ch.stallReported) {
                    const std::string what = ch.getName() + " stopped reporting for " + std::to_string((now - st.heartbeatNs) / 1'000'000) +
                                             " ms" + (ch.isSource() ? " (is the driver's read() hanging?)" : "");
                    std::fprintf(stderr, "rtmsk run: warning: %s\n", what.c_str());
                    stalls.push_back(what);
                }
                ch.stallReported = stalled;
            }
        }
        int status = 0;
        const pid_t pid = waitpid(-1, &status, WNOHANG);
        if (pid == 0) {
            usleep(2000);
            continue;
        }
        if (pid < 0) break;  // no children left
        for (auto& ch : children) {
            if (ch.pid != pid) continue;
            const bool clean = WIFEXITED(status) && WEXITSTATUS(status) == 0;
            // A worker that died holding the chain's baton: freed, and its
            // stages' state marked lost (the next holder starts it afresh).
            if (segments.chainBaton && segments.chainBaton->reclaimFrom(pid))
                std::fprintf(stderr, "rtmsk run: %s died running the stages after IK; the next worker takes them over, the filter afresh\n",
                             ch.getName().c_str());
            const std::string how = WIFSIGNALED(status) ? "signal " + std::to_string(WTERMSIG(status)) : "exit code " + std::to_string(WEXITSTATUS(status));
            // A process that keeps dying as soon as it starts (it cannot load
            // its model, a broken install) is not restarted for ever.
            constexpr std::uint64_t kQuickDeathNs = 1'000'000'000ull;
            constexpr int kMaxQuickDeaths = 3;
            ch.quickDeaths = monotonicNanos() - ch.startedNs < kQuickDeathNs ? ch.quickDeaths + 1 : 0;
            const bool restartable = !clean && ch.process.isRestartedOnCrash() && !stopping;
            if (restartable && ch.quickDeaths >= kMaxQuickDeaths)
                std::fprintf(stderr, "rtmsk run: %s died %d times in a row within %.0f s of starting; not restarting it\n", ch.getName().c_str(),
                             ch.quickDeaths, kQuickDeathNs * 1e-9);
            if (restartable && ch.quickDeaths < kMaxQuickDeaths) {
                const auto t0 = std::chrono::steady_clock::now();
                ch.pid = spawn(c, ch, fifoWarned);
                ch.startedNs = monotonicNanos();
                ++summary.restarts;
                std::fprintf(stderr, "rtmsk run: %s died (%s); restarted in %.1f ms\n", ch.getName().c_str(), how.c_str(),
                             std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
                break;
            }
            ch.finished = true;
            if (ch.hasSink() && !clean) recorderDied = true;
            if (!clean && !ch.killed && !failed) {
                failed = true;
                failure = ch.getName() + " stopped with " + how;
                std::fprintf(stderr, "rtmsk run: %s; stopping the pipeline\n", failure.c_str());
                beginStop();
            }
        }
    }
    // A recorder that died (or was killed in the stop) left .partial tables: complete them.
    long salvagedRows = -1;
    if (recorderDied) {
        try {
            const long rows = salvagedRows = finishRecording(c.outputDirectory);
            if (rows >= 0) std::fprintf(stderr, "rtmsk run: completed the recording the recorder left: %ld rows in every table\n", rows);
        } catch (const std::exception& e) {
            std::fprintf(stderr, "rtmsk run: could not complete the recording: %s\n", e.what());
        }
    }
    // Every stage's final counts, read once.
    std::vector<StageStats> finalStats;
    StageStats acq{}, seq{}, rec{}, faults{};
    std::vector<std::string> stageNames;
    for (const Child& ch : children)
        for (std::size_t k = 0; k < ch.process.stages.size(); ++k) {
            const StageSpec& spec = *ch.process.stages[k];
            if (isSharedWithWorkerZero(ch, spec, c)) continue;
            finalStats.push_back(statsOf(ch.statsSlots[k]));
            stageNames.push_back(spec.role + (spec.perWorker ? std::to_string(ch.index) : std::string()));
            const StageStats& st = finalStats.back();
            const std::string role = spec.role;
            if (!spec.input) acq = st;
            if (!spec.output) rec = st;
            if (role == "sequencer") seq = st;
            if (role == "filter") faults.timeFaults += st.timeFaults;
            faults.outliers += st.outliers;
            if (role == "ik")
                for (int i = 0; i < kMaxOutlierMarkers; ++i) faults.outliersByMarker[i] += st.outliersByMarker[i];
            faults.resets += st.resets;
            faults.invalidPoses += st.invalidPoses;
            faults.soFailures += st.soFailures;
        }
    summary.acquired = acq.framesIn;
    summary.refused = acq.badSamples;
    summary.deviceLost = acq.deviceLost;
    summary.invalidPoses = faults.invalidPoses;
    summary.soFailures = faults.soFailures;
    summary.deviceClockDriftPpm = static_cast<double>(acq.clockDriftPpb) * 1e-3;
    summary.deviceClockResets = acq.clockResets;
    summary.dropped = acq.dropped;
    summary.takenFromWorkers = acq.lost;
    summary.lost = seq.lost;
    // A recorder that died reported its count a while before: the rows on disk are the truth.
    summary.recorded = salvagedRows >= 0 ? static_cast<std::uint64_t>(salvagedRows) : rec.framesIn;
    summary.lappedRecorder = rec.dropped;
    const std::uint64_t accounted = summary.refused + summary.dropped + summary.lost + summary.recorded + summary.lappedRecorder;
    summary.inFlight = summary.acquired > accounted ? summary.acquired - accounted : 0;
    summary.exitCode = failed || timedOut ? 1 : 0;
    const double span = rec.lastDoneNs > rec.firstAcquiredNs ? static_cast<double>(rec.lastDoneNs - rec.firstAcquiredNs) * 1e-9 : 0;
    summary.framesPerSecond = span > 0 && rec.framesIn > 1 ? static_cast<double>(rec.framesIn - 1) / span : 0;
    if (!quiet) {
        const auto n = [](std::uint64_t v) { return static_cast<unsigned long long>(v); };
        std::printf("\npipeline summary (instance %s)\n", c.instance.c_str());
        std::printf("  frames acquired %llu = refused (bad driver output) %llu + dropped at acquisition (IK behind) %llu\n"
                    "    + lost in the pipeline %llu + recorded %llu + recorder lapped %llu + in flight when a stage failed %llu\n",
                    n(summary.acquired), n(summary.refused), n(summary.dropped), n(summary.lost), n(summary.recorded), n(summary.lappedRecorder),
                    n(summary.inFlight));
        std::printf("  before acquisition: device frames the driver reports lost (frame-number gaps, broken packets) %llu\n",
                    n(summary.deviceLost));
        if (summary.deviceClockDriftPpm != 0 || summary.deviceClockResets)
            std::printf("  device clock: %+.1f ppm against this host, %llu restarts (scheduled arrival = device time on this clock)\n",
                        summary.deviceClockDriftPpm, n(summary.deviceClockResets));
        std::printf("  of the lost: taken from a crashed or frozen IK worker %llu; stage restarts %llu\n", n(summary.takenFromWorkers),
                    n(summary.restarts));
        std::printf("  faults handled: driver values replaced %llu, time stamps not increasing %llu, filter restarts %llu, "
                    "marker outliers rejected %llu, IK restarts from the default pose %llu\n",
                    n(acq.badValues), n(acq.timeFaults), n(faults.timeFaults), n(faults.outliers), n(faults.resets));
        if (faults.outliers) {
            std::string byMarker;
            for (std::size_t i = 0; i < labels.markers.size() && i < static_cast<std::size_t>(kMaxOutlierMarkers); ++i)
                if (faults.outliersByMarker[i]) byMarker += " " + labels.markers[i] + " " + std::to_string(faults.outliersByMarker[i]);
            std::printf("  marker outliers by marker (frames):%s\n", byMarker.c_str());
        }
        std::printf("  frames without a pose (fewer markers than ik.min_markers; flagged, NaN, not in the motion tables) %llu\n",
                    n(faults.invalidPoses));
        if (c.musclesEnabled)
            std::printf("  static optimisation (%zu muscles and reserves): frames not converged (flagged, kept) %llu\n", labels.actuators.size(),
                        n(faults.soFailures));
        if (!labels.orientations.empty())
            std::printf("  IMU orientations missing (sensor-frames; IK tracked the other sensors) %llu of %llu\n", n(acq.imuDropouts),
                        n(acq.framesOut * labels.orientations.size()));
        std::printf("  throughput %.0f frames/s (first frame acquired to last frame done)\n", summary.framesPerSecond);
        if (segments.chainBaton)
            std::printf("  stages after IK run by the worker that finished the frame: taken over from another worker %llu times\n",
                        n(segments.chainBaton->getMoves()));
        std::printf("  frames through each stage:");
        for (std::size_t k = 0; k < stageNames.size(); ++k)
            std::printf(" %s %llu/%llu", stageNames[k].c_str(), n(finalStats[k].framesIn), n(finalStats[k].framesOut));
        std::printf(" (in/out)\n");
        std::printf("  latency per span (us):                 p50      p99    p99.9      max\n");
        for (std::uint32_t k = 0; k < kNumSpans; ++k)
            std::printf("    %-34s %8.1f %8.1f %8.1f %8.1f\n", getSpanName(k), rec.p50[k] / 1e3, rec.p99[k] / 1e3, rec.p999[k] / 1e3, rec.max[k] / 1e3);
        std::printf("  output: %s/{ik.mot (IK), q.mot, qdot.sto, qddot.sto (filtered), tau.sto, joint_loads.sto (frames with a pose), "
                    "ik_marker_errors.sto, latency.sto (every frame)%s}\n",
                    c.outputDirectory.c_str(), c.musclesEnabled ? ", StaticOptimization_activation.sto, StaticOptimization_force.sto" : "");
        for (const std::string& st : stalls) std::printf("  STALLED: %s\n", st.c_str());
        if (failed) std::printf("  FAILED: %s\n", failure.c_str());
        if (timedOut) std::printf("  FAILED: the stop timed out and a stage was killed\n");
    }
    segments.unlinkAll();
    return summary;
}

}  // namespace rtmsk::pipeline
