#include "pipeline/supervisor.hpp"

#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <optional>
#include <set>
#include <vector>

#include "algorithm/inverse_dynamics.hpp"
#include "common/error.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "pipeline/registry.hpp"
#include "plugins/host/driver_host.hpp"
#include "shm/broadcast_ring.hpp"
#include "shm/latest_value.hpp"
#include "shm/spsc_ring.hpp"
#include "shm/work_queue.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

namespace {

std::atomic<int> gSignal{0};
void onSignal(int s) { gSignal.store(s); }

// A driver may name at most this many markers: more is a broken descriptor, not a lab.
constexpr std::uint32_t kDriverMarkerLimit = 100000;
constexpr std::uint32_t kDriverPlateLimit = 64;

// What the driver delivers, asked of it once before anything is sized. The
// acquisition stage later checks that the driver still delivers the same.
struct DriverShape {
    std::vector<std::string> markers;
    std::uint32_t plates = 0;
};

DriverShape probeDriver(const PipelineConfig& c) {
    plugins::DriverHost driver(c.driverPlugin);
    for (const auto& [k, v] : c.driverOptions) driver.configure(k, v);
    const rtmsk_driver_info& info = driver.start();
    const auto refuse = [&](const std::string& why) { return Error("driver plugin " + c.driverPlugin + ": " + why); };
    if (info.num_markers > kDriverMarkerLimit)
        throw refuse("reports " + std::to_string(info.num_markers) + " markers, more than it can deliver (at most " +
                     std::to_string(kDriverMarkerLimit) + ")");
    if (info.num_plates > kDriverPlateLimit)
        throw refuse("reports " + std::to_string(info.num_plates) + " force plates, more than any lab has (at most " +
                     std::to_string(kDriverPlateLimit) + ")");
    DriverShape shape;
    std::set<std::string> seen;
    for (std::uint32_t i = 0; i < info.num_markers; ++i) {
        const char* name = info.marker_names[i];
        if (!name || !*name) throw refuse("marker " + std::to_string(i) + " of " + std::to_string(info.num_markers) + " has no name");
        if (!seen.insert(name).second) throw refuse("names marker '" + std::string(name) + "' twice");
        shape.markers.emplace_back(name);
    }
    shape.plates = info.num_plates;
    if (shape.plates != c.plateBodies.size())
        throw refuse("reports " + std::to_string(shape.plates) + " force plates but loads.bodies in " + c.file + " names " +
                     std::to_string(c.plateBodies.size()) + " bodies");
    driver.stop();
    return shape;
}

// The labels and sizes of every frame: from the model and the driver.
Labels makeLabels(const PipelineConfig& c) {
    const Model model = loadOsimModel(c.modelFile);
    const DriverShape driver = probeDriver(c);
    Labels l;
    l.modelName = model.name;
    l.modelFile = c.modelFile;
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
    for (const auto& b : c.plateBodies) {
        if (model.findBody(b) < 0) throw Error(c.file + ": 'loads.bodies': the model has no body '" + b + "'");
        l.plateBodies.push_back(b);
    }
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

    void unlinkAll() {
        for (auto& s : queues) s.updSegment().unlink();
        for (auto& s : rings) s.updSegment().unlink();
        for (auto& s : broadcasts) s.updSegment().unlink();
        for (auto& s : stats) s.updSegment().unlink();
        if (info) info->updSegment().unlink();
    }
};

void createChannels(const PipelineConfig& c, const FrameCounts& counts, Segments& out) {
    for (const ChannelSpec& spec : kChannels) {
        const std::uint32_t bytes = FrameLayout::make(counts, spec.fields).frameBytes, capacity = c.channelCapacity * spec.capacityFactor;
        for (int w = 0; w < (spec.perWorker ? c.ikWorkers : 1); ++w) {
            const std::string name = getChannelName(spec, w);
            switch (spec.kind) {
                case ChannelKind::WorkQueue: out.queues.push_back(WorkQueue<FrameHeader>::create(c.instance, name, capacity, bytes)); break;
                case ChannelKind::Spsc: out.rings.push_back(SpscRing<FrameHeader>::create(c.instance, name, capacity, bytes)); break;
                case ChannelKind::Broadcast: out.broadcasts.push_back(BroadcastRing<FrameHeader>::create(c.instance, name, capacity, bytes)); break;
                case ChannelKind::LatestValue: throw Error("channel " + name + ": latest-value channels carry no frames");
            }
        }
    }
}

void publishInfo(const PipelineConfig& c, const Labels& labels, Segments& out) {
    const std::vector<std::uint64_t> words = encodePipelineInfo(labels, makeChannelLayout(channel::kOutput, labels.getCounts()), monotonicNanos());
    const auto bytes = static_cast<std::uint32_t>(8 * words.size());
    const auto aligned = allocateSized<PipelineInfo>(bytes);
    std::memcpy(static_cast<void*>(aligned.get()), words.data(), bytes);
    out.info.emplace(LatestValue<PipelineInfo>::create(c.instance, channel::kInfo, bytes));
    out.info->write(aligned[0]);
}

struct Child {
    const StageSpec* spec;
    int index;
    int cpu;
    pid_t pid = -1;
    bool finished = false;
    std::string getName() const { return spec->role + (spec->perWorker ? " " + std::to_string(index) : std::string()); }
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
        if (c.fifoPriority > 0) {
            sched_param p{};
            p.sched_priority = c.fifoPriority;
            sched_setscheduler(0, SCHED_FIFO, &p);  // failure is reported by the supervisor
        }
        const std::string index = std::to_string(ch.index);
        execl("/proc/self/exe", "rtmsk", "__stage", ch.spec->role, c.file.c_str(), index.c_str(), static_cast<char*>(nullptr));
        _exit(127);
    }
    if (c.fifoPriority > 0 && !fifoWarned) {
        sched_param p{};
        p.sched_priority = c.fifoPriority;
        if (sched_setscheduler(pid, SCHED_FIFO, &p) != 0) {
            std::fprintf(stderr, "rtmsk run: warning: SCHED_FIFO priority %d not permitted (%s); stages run with normal scheduling\n",
                         c.fifoPriority, std::strerror(errno));
            fifoWarned = true;
        }
    }
    return pid;
}

StageStats readStats(const PipelineConfig& c, const std::string& role, int index) {
    StageStats s{};
    auto slot = LatestValue<StageStats>::attach(c.instance, getStatsChannelName(role, index), Access::ReadOnly);
    slot.read(s);
    return s;
}

// A stage that reads a broadcast ring must be attached before the first frame exists.
bool mustBeReadyFirst(const StageSpec& s) { return s.input && findChannel(s.input).kind == ChannelKind::Broadcast; }

}  // namespace

RunSummary runPipeline(const PipelineConfig& c, bool quiet) {
    const Labels labels = makeLabels(c);
    if (c.lockMemory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
        std::fprintf(stderr, "rtmsk run: warning: mlockall not permitted (%s)\n", std::strerror(errno));
    Segments segments;
    std::vector<Child> children;
    try {
        createChannels(c, labels.getCounts(), segments);
        publishInfo(c, labels, segments);
        for (const StageSpec& spec : getStageRegistry())
            for (int i = 0; i < countInstances(spec, c); ++i) {
                const int index = spec.perWorker ? i : -1;
                segments.stats.push_back(LatestValue<StageStats>::create(c.instance, getStatsChannelName(spec.role, index)));
                children.push_back({&spec, index, c.getCpu(spec.role, i)});
            }
    } catch (...) {
        segments.unlinkAll();
        throw;
    }

    struct sigaction sa{};
    sa.sa_handler = onSignal;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    bool fifoWarned = false;
    RunSummary summary;
    // Downstream first, the source last, once every broadcast reader is attached.
    for (auto it = children.rbegin(); it != children.rend(); ++it) {
        if (!it->spec->input) {
            const auto deadline = monotonicNanos() + 10'000'000'000ull;
            for (const Child& ch : children)
                if (mustBeReadyFirst(*ch.spec))
                    while (readStats(c, ch.spec->role, ch.index).heartbeatNs == 0 && monotonicNanos() < deadline) usleep(1000);
        }
        it->pid = spawn(c, *it, fifoWarned);
    }
    if (!quiet)
        std::fprintf(stderr, "rtmsk run: instance '%s', %d IK worker(s), %zu processes; frames sized for %zu coordinates, %zu marker tasks, %d plates, %zu joints\n",
                     c.instance.c_str(), c.ikWorkers, children.size(), labels.coordinates.size(), labels.markers.size(), labels.getNumPlates(),
                     labels.joints.size());

    bool stopping = false, failed = false;
    std::string failure;
    auto stopAll = [&](int sig) {
        for (auto& ch : children)
            if (!ch.finished && ch.pid > 0) kill(ch.pid, sig);
    };
    std::uint64_t stopDeadline = 0;
    for (;;) {
        if (gSignal.load() && !stopping) {
            // Stop at the source; the end of stream then drains every stage in order.
            stopping = true;
            stopDeadline = monotonicNanos() + 5'000'000'000ull;
            for (auto& ch : children)
                if (!ch.spec->input && !ch.finished) kill(ch.pid, SIGTERM);
        }
        if (stopDeadline && monotonicNanos() > stopDeadline) {
            stopAll(SIGKILL);
            stopDeadline = 0;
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
            if (!clean && ch.spec->restartOnCrash && !stopping && !failed) {
                const auto t0 = std::chrono::steady_clock::now();
                ch.pid = spawn(c, ch, fifoWarned);
                ++summary.workerRestarts;
                std::fprintf(stderr, "rtmsk run: %s died (%s %d); restarted in %.1f ms\n", ch.getName().c_str(),
                             WIFSIGNALED(status) ? "signal" : "exit", WIFSIGNALED(status) ? WTERMSIG(status) : WEXITSTATUS(status),
                             std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
                break;
            }
            ch.finished = true;
            if (!clean && !failed && !(stopping && WIFSIGNALED(status))) {
                failed = true;
                failure = ch.getName() + " stopped with " +
                          (WIFSIGNALED(status) ? "signal " + std::to_string(WTERMSIG(status)) : "exit code " + std::to_string(WEXITSTATUS(status)));
                std::fprintf(stderr, "rtmsk run: %s; stopping the pipeline\n", failure.c_str());
                stopping = true;
                stopAll(SIGKILL);
            }
        }
    }
    const StageStats acq = readStats(c, getSourceStage().role, -1), seq = readStats(c, "sequencer", -1), rec = readStats(c, "recorder", -1);
    summary.acquired = acq.framesIn;
    summary.dropped = acq.dropped;
    summary.lostInQueue = acq.lost;
    summary.lostInSequencer = seq.lost;
    summary.recorded = rec.framesIn;
    summary.lappedRecorder = rec.dropped;
    summary.exitCode = failed ? 1 : 0;
    if (!quiet) {
        std::printf("\npipeline summary (instance %s)\n", c.instance.c_str());
        std::printf("  frames acquired %llu, dropped at acquisition (IK behind) %llu, lost with a crashed worker %llu,\n"
                    "  declared lost by the sequencer %llu, recorded %llu, recorder lapped %llu, IK worker restarts %llu\n",
                    (unsigned long long)summary.acquired, (unsigned long long)summary.dropped, (unsigned long long)summary.lostInQueue,
                    (unsigned long long)summary.lostInSequencer, (unsigned long long)summary.recorded, (unsigned long long)summary.lappedRecorder,
                    (unsigned long long)summary.workerRestarts);
        const double span = rec.lastDoneNs > rec.firstAcquiredNs ? (rec.lastDoneNs - rec.firstAcquiredNs) * 1e-9 : 0;
        std::printf("  throughput %.0f frames/s (first frame acquired to last frame done)\n", span > 0 ? (rec.framesIn - 1) / span : 0.0);
        std::printf("  frames through each stage:");
        for (const Child& ch : children) {
            const StageStats st = readStats(c, ch.spec->role, ch.index);
            std::printf(" %s%s %llu/%llu", ch.spec->role, ch.index >= 0 ? std::to_string(ch.index).c_str() : "", (unsigned long long)st.framesIn,
                        (unsigned long long)st.framesOut);
        }
        std::printf(" (in/out)\n");
        std::printf("  latency per span (us):                 p50      p99    p99.9      max\n");
        for (std::uint32_t k = 0; k < kNumSpans; ++k)
            std::printf("    %-34s %8.1f %8.1f %8.1f %8.1f\n", getSpanName(k), rec.p50[k] / 1e3, rec.p99[k] / 1e3, rec.p999[k] / 1e3, rec.max[k] / 1e3);
        std::printf("  output: %s/{ik.mot (IK), q.mot, qdot.sto, qddot.sto (filtered), tau.sto, latency.sto}\n", c.outputDirectory.c_str());
        if (failed) std::printf("  FAILED: %s\n", failure.c_str());
    }
    segments.unlinkAll();
    return summary;
}

}  // namespace rtmsk::pipeline
