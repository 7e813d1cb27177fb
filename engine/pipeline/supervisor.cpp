#include "supervisor.hpp"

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
#include <map>
#include <vector>

#include "core/error.hpp"
#include "core/inverse_dynamics.hpp"
#include "core/osim_loader.hpp"
#include "frames.hpp"
#include "shm/broadcast_ring.hpp"
#include "shm/latest_value.hpp"
#include "shm/spsc_ring.hpp"
#include "shm/work_queue.hpp"
#include "stages.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

namespace {

std::atomic<int> gSignal{0};
void onSignal(int s) { gSignal.store(s); }

struct Child {
    std::string role;
    int index = -1;
    int cpu = -1;
    pid_t pid = -1;
    bool finished = false;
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
        execl("/proc/self/exe", "rtmsk", "__stage", ch.role.c_str(), c.file.c_str(), index.c_str(), static_cast<char*>(nullptr));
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
    auto slot = LatestValue<StageStats>::attach(c.instance, statsChannel(role, index), Access::ReadOnly);
    slot.read(s);
    return s;
}

}  // namespace

// Labels for readers, from the model; also refuses a model the fixed-size
// frames cannot carry, before any process starts.
static PipelineInfo makePipelineInfo(const PipelineConfig& c) {
    const Model model = loadOsimModel(c.modelFile);
    const int nq = model.getNumCoordinates(), nj = static_cast<int>(model.joints.size());
    if (nq > kMaxCoordinates || nj > kMaxJoints || static_cast<int>(c.plateBodies.size()) > kMaxPlates)
        throw Error(c.modelFile + ": the model has " + std::to_string(nq) + " coordinates, " + std::to_string(nj) + " joints and " +
                    std::to_string(c.plateBodies.size()) + " plates; pipeline frames carry at most " + std::to_string(kMaxCoordinates) +
                    ", " + std::to_string(kMaxJoints) + " and " + std::to_string(kMaxPlates) + " (engine/pipeline/frames.hpp)");
    PipelineInfo info{};
    info.layoutVersion = PipelineInfo::kLayoutVersion;
    info.numCoordinates = static_cast<std::uint32_t>(nq);
    info.numJoints = static_cast<std::uint32_t>(nj);
    info.numPlates = static_cast<std::uint32_t>(c.plateBodies.size());
    info.startedNs = monotonicNanos();
    const auto put = [](char* out, std::size_t size, const std::string& text) { std::snprintf(out, size, "%s", text.c_str()); };
    put(info.modelName, sizeof info.modelName, model.name);
    put(info.modelFile, sizeof info.modelFile, c.modelFile);
    const std::vector<std::string> forceLabels = InverseDynamicsSolver(model).getLabels();
    for (int i = 0; i < nq; ++i) {
        const auto type = model.coordinates[static_cast<std::size_t>(i)].motionType;
        put(info.coordinateNames[i], sizeof info.coordinateNames[i], model.coordinates[static_cast<std::size_t>(i)].name);
        put(info.coordinateUnits[i], sizeof info.coordinateUnits[i], type == MotionType::Translational ? "m" : type == MotionType::Rotational ? "rad" : "-");
        put(info.forceNames[i], sizeof info.forceNames[i], forceLabels[static_cast<std::size_t>(i)]);
        put(info.forceUnits[i], sizeof info.forceUnits[i], type == MotionType::Rotational ? "N m" : "N");  // as the labels: _moment or _force
    }
    for (int j = 0; j < nj; ++j) {
        const Joint& joint = model.joints[static_cast<std::size_t>(j)];
        put(info.jointNames[j], sizeof info.jointNames[j], joint.name);
        info.jointParent[j] = joint.parentBody > 0 ? model.bodies[static_cast<std::size_t>(joint.parentBody)].joint : -1;
    }
    return info;
}

RunSummary runPipeline(const PipelineConfig& c, bool quiet) {
    const PipelineInfo pipelineInfo = makePipelineInfo(c);
    if (c.lockMemory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
        std::fprintf(stderr, "rtmsk run: warning: mlockall not permitted (%s)\n", std::strerror(errno));
    // Every segment is created here and lives as long as the supervisor, so a
    // crashing stage never takes a channel down with it.
    const std::uint32_t cap = c.channelCapacity;
    auto markers = WorkQueue<MarkerFrame>::create(c.instance, "markers", cap);
    std::vector<SpscRing<IkFrame>> ikRings;
    for (int w = 0; w < c.ikWorkers; ++w) ikRings.push_back(SpscRing<IkFrame>::create(c.instance, ikChannel(w), cap));
    auto sequenced = SpscRing<IkFrame>::create(c.instance, "sequenced", cap);
    auto filtered = SpscRing<OutputFrame>::create(c.instance, "filtered", cap);
    auto output = BroadcastRing<OutputFrame>::create(c.instance, "output", 4 * cap);
    auto markerSet = LatestValue<MarkerSet>::create(c.instance, "markerset");
    auto info = LatestValue<PipelineInfo>::create(c.instance, "info");
    info.write(pipelineInfo);
    std::vector<LatestValue<StageStats>> stats;
    std::vector<std::pair<std::string, int>> statNames = {{"acquisition", -1}, {"sequencer", -1}, {"filter", -1}, {"dynamics", -1}, {"recorder", -1}};
    for (int w = 0; w < c.ikWorkers; ++w) statNames.push_back({"ik", w});
    for (const auto& [role, idx] : statNames) stats.push_back(LatestValue<StageStats>::create(c.instance, statsChannel(role, idx)));
    auto removeAll = [&] {
        markers.updSegment().unlink();
        for (auto& r : ikRings) r.updSegment().unlink();
        sequenced.updSegment().unlink();
        filtered.updSegment().unlink();
        output.updSegment().unlink();
        markerSet.updSegment().unlink();
        info.updSegment().unlink();
        for (auto& s : stats) s.updSegment().unlink();
    };

    std::vector<Child> children = {{"recorder", -1, c.cpuRecorder}, {"dynamics", -1, c.cpuDynamics}, {"filter", -1, c.cpuFilter},
                                   {"sequencer", -1, c.cpuSequencer}};
    for (int w = 0; w < c.ikWorkers; ++w)
        children.push_back({"ik", w, c.cpuIk.empty() ? -1 : c.cpuIk[static_cast<std::size_t>(w) % c.cpuIk.size()]});
    children.push_back({"acquisition", -1, c.cpuAcquisition});

    struct sigaction sa{};
    sa.sa_handler = onSignal;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    bool fifoWarned = false;
    RunSummary summary;
    // The recorder must be reading before the first frame exists.
    for (auto& ch : children) {
        if (ch.role == "acquisition") {
            const auto deadline = monotonicNanos() + 10'000'000'000ull;
            while (readStats(c, "recorder", -1).heartbeatNs == 0 && monotonicNanos() < deadline) usleep(1000);
        }
        ch.pid = spawn(c, ch, fifoWarned);
    }
    if (!quiet) std::fprintf(stderr, "rtmsk run: instance '%s', %d IK worker(s), %zu processes started\n", c.instance.c_str(), c.ikWorkers, children.size());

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
                if (ch.role == "acquisition" && !ch.finished) kill(ch.pid, SIGTERM);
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
            if (!clean && ch.role == "ik" && !stopping && !failed) {
                const auto t0 = std::chrono::steady_clock::now();
                ch.pid = spawn(c, ch, fifoWarned);
                ++summary.workerRestarts;
                std::fprintf(stderr, "rtmsk run: IK worker %d died (%s %d); restarted in %.1f ms\n", ch.index,
                             WIFSIGNALED(status) ? "signal" : "exit", WIFSIGNALED(status) ? WTERMSIG(status) : WEXITSTATUS(status),
                             std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
                break;
            }
            ch.finished = true;
            if (!clean && !failed && !(stopping && WIFSIGNALED(status))) {
                failed = true;
                failure = ch.role + (ch.index >= 0 ? " " + std::to_string(ch.index) : "") + " stopped with " +
                          (WIFSIGNALED(status) ? "signal " + std::to_string(WTERMSIG(status)) : "exit code " + std::to_string(WEXITSTATUS(status)));
                std::fprintf(stderr, "rtmsk run: %s; stopping the pipeline\n", failure.c_str());
                stopping = true;
                stopAll(SIGKILL);
            }
        }
    }
    const StageStats acq = readStats(c, "acquisition", -1), seq = readStats(c, "sequencer", -1), rec = readStats(c, "recorder", -1);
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
        for (const auto& [role, idx] : statNames) {
            const StageStats st = readStats(c, role, idx);
            std::printf(" %s%s %llu/%llu", role.c_str(), idx >= 0 ? std::to_string(idx).c_str() : "", (unsigned long long)st.framesIn,
                        (unsigned long long)st.framesOut);
        }
        std::printf(" (in/out)\n");
        static const char* spans[6] = {"queue wait (acquired -> IK start)", "IK solve", "IK end -> sequenced", "filter", "inverse dynamics",
                                       "end to end (acquired -> ID done)"};
        std::printf("  latency per stage (us):           p50      p99    p99.9      max\n");
        for (int k = 0; k < 6; ++k)
            std::printf("    %-34s %8.1f %8.1f %8.1f %8.1f\n", spans[k], rec.p50[k] / 1e3, rec.p99[k] / 1e3, rec.p999[k] / 1e3, rec.max[k] / 1e3);
        std::printf("  output: %s/{ik.mot (IK), q.mot, qdot.sto, qddot.sto (filtered), tau.sto, latency.sto}\n", c.outputDirectory.c_str());
        if (failed) std::printf("  FAILED: %s\n", failure.c_str());
    }
    removeAll();
    return summary;
}

}  // namespace rtmsk::pipeline
