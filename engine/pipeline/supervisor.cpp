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
#include <string>
#include <vector>

#include "common/error.hpp"
#include "pipeline/config_resolution.hpp"
#include "pipeline/recording.hpp"
#include "pipeline/registry.hpp"
#include "pipeline/run_plan.hpp"
#include "pipeline/segments.hpp"
#include "trial/ik_tasks.hpp"
#include "trial/joint_loads.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

namespace {

std::atomic<int> gSignal{0};
void onSignal(int s) { gSignal.store(s); }

// A stage that reads a broadcast ring must be attached before the first frame exists.
bool mustBeReadyFirst(const StageSpec& s) { return s.input && findChannel(s.input).kind == ChannelKind::Broadcast; }

// One process of the run (a stage, or a chain of them: layout.processes).
struct Child {
    ProcessSpec process;
    int index;  // instance of a per-worker stage, else -1
    int cpu;
    std::vector<std::size_t> statsSlots;  // into RunSegments::stats, one per stage of the process
    pid_t pid = -1;
    std::uint64_t startedNs = 0;
    int quickDeaths = 0;  // deaths in a row within kQuickDeathNs of starting
    bool finished = false, killed = false, stallReported = false;
    const StageSpec& getHead() const { return process.getHead(); }
    bool isSource() const { return !getHead().input; }
    bool hasSink() const { return !process.stages.back()->output; }
    bool isLive() const { return !finished && pid > 0; }
    std::string getName() const { return process.getName() + (getHead().perWorker ? " " + std::to_string(index) : std::string()); }
};

// Starts, watches and stops the stage processes of one run. The state of
// the watch is its members: which children live, whether a stop is under
// way, what failed and what stalled.
class Supervisor {
public:
    Supervisor(const RunPlan& plan, RunSegments& segments, bool quiet) : plan_(plan), c_(plan.config), segments_(segments), quiet_(quiet) {}

    // Every process of the layout, with its statistics slots, before any starts.
    void createChildren() {
        for (const ProcessSpec& process : getProcessLayout(c_))
            for (int i = 0; i < countInstances(process.getHead(), c_); ++i) {
                Child child{process, process.getHead().perWorker ? i : -1, process.getCpu(c_, i), {}};
                for (std::size_t k = 0; k < process.stages.size(); ++k) {
                    const StageSpec& spec = *process.stages[k];
                    // Handed over, the stages after IK are one each, whichever worker runs them: worker 0's slots.
                    if (isSharedWithWorkerZero(child, spec)) {
                        child.statsSlots.push_back(children_[children_.size() - static_cast<std::size_t>(i)].statsSlots[k]);  // pushed i children ago
                        continue;
                    }
                    child.statsSlots.push_back(segments_.stats.size());
                    segments_.stats.push_back(LatestValue<StageStats>::create(c_.instance, getStatsChannelName(spec, i)));
                }
                children_.push_back(std::move(child));
            }
    }

    // Downstream first, the source last, once every broadcast reader is attached.
    void startChildren() {
        for (auto it = children_.rbegin(); it != children_.rend(); ++it) {
            if (it->isSource()) {
                const auto deadline = monotonicNanos() + 10'000'000'000ull;
                for (const Child& ch : children_)
                    for (std::size_t k = 0; k < ch.process.stages.size(); ++k)
                        if (mustBeReadyFirst(*ch.process.stages[k]))
                            while (readStats(ch.statsSlots[k]).heartbeatNs == 0 && monotonicNanos() < deadline) usleep(1000);
            }
            it->pid = spawn(*it);
            it->startedNs = monotonicNanos();
        }
        if (!quiet_)
            std::fprintf(stderr,
                         "rtmsk run: instance '%s', %d IK worker(s), %zu processes (layout %s); frames sized for %zu coordinates, %zu marker "
                         "tasks, %zu orientation tasks, %d plates, %zu joints\n",
                         c_.instance.c_str(), c_.ik.workers, children_.size(), c_.layout.name.c_str(), plan_.labels.coordinates.size(),
                         plan_.labels.markers.size(), plan_.labels.orientations.size(), plan_.labels.getNumPlates(), plan_.labels.joints.size());
    }

    // Until every child has exited: a stop (signal, failure) reaches all of
    // them at once; crashed stages restart where the table allows.
    // stopAtNs: a stop begins then (monotonic ns; 0: never by time).
    void watch(std::uint64_t stopAtNs) {
        for (;;) {
            if (gSignal.load() || (stopAtNs && monotonicNanos() >= stopAtNs)) beginStop();
            const std::uint64_t now = monotonicNanos();  // after a stop began: never before its start
            if (stopping_) killLateStages(now);
            else checkStoppedBatonHolder(now);
            if (now > nextHeartbeatCheckNs_) {
                nextHeartbeatCheckNs_ = now + 200'000'000ull;
                checkHeartbeats(now);
            }
            int status = 0;
            const pid_t pid = waitpid(-1, &status, WNOHANG);
            if (pid == 0) {
                usleep(2000);
                continue;
            }
            if (pid < 0) break;  // no children left
            reap(pid, status);
        }
    }

    // The recorder's files completed if it died, and each stage's last counts.
    RunSummary finish() {
        // A recorder that died (or was killed in the stop) left .partial tables: complete them.
        if (recorderDied_) {
            try {
                end_.salvagedRows = finishRecording(c_.output.directory);
                if (end_.salvagedRows >= 0)
                    std::fprintf(stderr, "rtmsk run: completed the recording the recorder left: %ld rows in every table\n", end_.salvagedRows);
            } catch (const std::exception& e) {
                std::fprintf(stderr, "rtmsk run: could not complete the recording: %s\n", e.what());
            }
        }
        std::vector<StageReport> stages;
        for (const Child& ch : children_)
            for (std::size_t k = 0; k < ch.process.stages.size(); ++k) {
                const StageSpec& spec = *ch.process.stages[k];
                if (isSharedWithWorkerZero(ch, spec)) continue;
                stages.push_back({spec.role + (spec.perWorker ? std::to_string(ch.index) : std::string()), &spec, readStats(ch.statsSlots[k])});
            }
        end_.handedOver = segments_.chainBaton.has_value();
        end_.batonMoves = segments_.chainBaton ? segments_.chainBaton->getMoves() : 0;
        return reportRun(plan_, stages, end_, quiet_);
    }

private:
    // A stop tells every stage at once; each drains what reaches it (the
    // source ends the stream, the others finish once their input is empty
    // and everything upstream has finished). A source that does not stop in
    // kSourceStopNs (a driver read() that never returns) is killed, which the
    // rest drain past; anything left after kStopNs is killed.
    static constexpr std::uint64_t kSourceStopNs = 2'000'000'000ull, kStopNs = 6'000'000'000ull, kStallNs = 1'000'000'000ull;
    // A process that keeps dying as soon as it starts (it cannot load its
    // model, a broken install) is not restarted for ever.
    static constexpr std::uint64_t kQuickDeathNs = 1'000'000'000ull;
    static constexpr int kMaxQuickDeaths = 3;

    StageStats readStats(std::size_t slot) {
        StageStats st{};
        segments_.stats[slot].read(st);
        return st;
    }

    // A stage of a handed-over chain after IK, in a worker's process other than
    // worker 0's: the same stage as worker 0's (one statistics slot, counted once).
    bool isSharedWithWorkerZero(const Child& ch, const StageSpec& spec) const {
        return ch.index > 0 && !spec.perWorker && isHandedOver(ch.process, c_);
    }

    pid_t spawn(const Child& ch) {
        const int priority = getFifoPriority(c_, ch.process);
        const pid_t pid = fork();
        if (pid < 0) throw Error(std::string("fork failed: ") + std::strerror(errno));
        if (pid == 0) {
            if (ch.cpu >= 0) {
                cpu_set_t set;
                CPU_ZERO(&set);
                CPU_SET(ch.cpu, &set);
                sched_setaffinity(0, sizeof set, &set);
            }
            if (priority > 0) {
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
            execl("/proc/self/exe", "rtmsk", "__stage", name.c_str(), c_.instance.c_str(), index.c_str(), supervisor.c_str(), static_cast<char*>(nullptr));
            _exit(127);
        }
        if (priority > 0 && !fifoWarned_) {
            sched_param p{};
            p.sched_priority = priority;
            if (sched_setscheduler(pid, SCHED_FIFO, &p) != 0) {
                std::fprintf(stderr, "rtmsk run: warning: SCHED_FIFO priority %d not permitted (%s); stages run with normal scheduling\n", priority,
                             std::strerror(errno));
                fifoWarned_ = true;
            }
        }
        return pid;
    }

    void beginStop() {
        if (stopping_) return;
        stopping_ = true;
        stopStartNs_ = monotonicNanos();
        for (Child& ch : children_)
            if (!ch.finished && ch.pid > 0) kill(ch.pid, SIGTERM);
    }

    void killLateStages(std::uint64_t now) {
        for (Child& ch : children_) {
            const bool late = (ch.isSource() && now - stopStartNs_ > kSourceStopNs) || now - stopStartNs_ > kStopNs;
            if (ch.isLive() && late && !ch.killed) {
                std::fprintf(stderr, "rtmsk run: %s did not stop within %.0f s; killing it\n", ch.getName().c_str(), (now - stopStartNs_) * 1e-9);
                kill(ch.pid, SIGCONT);  // a frozen stage must not ignore the kill
                kill(ch.pid, SIGKILL);
                ch.killed = true;
                end_.timedOut = true;
            }
        }
    }

    // A worker stopped (SIGSTOP, a debugger) while it holds the chain's baton
    // would hold every frame up until it resumes: after ik.deadline_ms it is
    // killed, as if it had crashed there (reclaimed, restarted, the filter afresh).
    void checkStoppedBatonHolder(std::uint64_t now) {
        if (!segments_.chainBaton) return;
        const pid_t holder = segments_.chainBaton->getHolder();
        if (holder <= 0 || !isProcessStopped(holder)) {
            stoppedHolder_ = 0;
        } else if (holder != stoppedHolder_) {
            stoppedHolder_ = holder, stoppedHolderSinceNs_ = now;
        } else if (now - stoppedHolderSinceNs_ > static_cast<std::uint64_t>(c_.ik.deadlineMs * 1e6)) {
            for (const Child& ch : children_)
                if (ch.pid == holder && ch.isLive()) {  // only a process of this run, never a pid the segment merely names
                    std::fprintf(stderr,
                                 "rtmsk run: %s was stopped for %.0f ms holding the stages after IK; killing it so that the other workers take "
                                 "them over\n",
                                 ch.getName().c_str(), (now - stoppedHolderSinceNs_) * 1e-6);
                    kill(holder, SIGKILL);
                }
            stoppedHolder_ = 0;
        }
    }

    // A stage whose heartbeat stops (a driver read() that hangs, a frozen
    // worker) is named once; `rtmsk top` shows the same age.
    void checkHeartbeats(std::uint64_t now) {
        for (Child& ch : children_) {
            if (!ch.isLive()) continue;
            const StageStats st = readStats(ch.statsSlots.front());  // the head waits; the rest of a chain beats when it steps them
            const bool stalled = st.heartbeatNs && !st.done && now > st.heartbeatNs && now - st.heartbeatNs > kStallNs;
            if (stalled && !ch.stallReported) {
                const std::string what = ch.getName() + " stopped reporting for " + std::to_string((now - st.heartbeatNs) / 1'000'000) + " ms" +
                                         (ch.isSource() ? " (is the driver's read() hanging?)" : "");
                std::fprintf(stderr, "rtmsk run: warning: %s\n", what.c_str());
                end_.stalls.push_back(what);
            }
            ch.stallReported = stalled;
        }
    }

    void reap(pid_t pid, int status) {
        for (Child& ch : children_) {
            if (ch.pid != pid) continue;
            const bool clean = WIFEXITED(status) && WEXITSTATUS(status) == 0;
            // A worker that died holding the chain's baton: freed, and its
            // stages' state marked lost (the next holder starts it afresh).
            if (segments_.chainBaton && segments_.chainBaton->reclaimFrom(pid))
                std::fprintf(stderr, "rtmsk run: %s died running the stages after IK; the next worker takes them over, the filter afresh\n",
                             ch.getName().c_str());
            const std::string how = WIFSIGNALED(status) ? "signal " + std::to_string(WTERMSIG(status)) : "exit code " + std::to_string(WEXITSTATUS(status));
            ch.quickDeaths = monotonicNanos() - ch.startedNs < kQuickDeathNs ? ch.quickDeaths + 1 : 0;
            const bool restartable = !clean && ch.process.isRestartedOnCrash() && !stopping_;
            if (restartable && ch.quickDeaths >= kMaxQuickDeaths)
                std::fprintf(stderr, "rtmsk run: %s died %d times in a row within %.0f s of starting; not restarting it\n", ch.getName().c_str(),
                             ch.quickDeaths, kQuickDeathNs * 1e-9);
            if (restartable && ch.quickDeaths < kMaxQuickDeaths) {
                const auto t0 = std::chrono::steady_clock::now();
                ch.pid = spawn(ch);
                ch.startedNs = monotonicNanos();
                ++end_.restarts;
                std::fprintf(stderr, "rtmsk run: %s died (%s); restarted in %.1f ms\n", ch.getName().c_str(), how.c_str(),
                             std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
                return;
            }
            ch.finished = true;
            if (ch.hasSink() && !clean) recorderDied_ = end_.recorderFailed = true;
            if (!clean && !ch.killed && !end_.failed) {
                end_.failed = true;
                end_.failure = ch.getName() + " stopped with " + how;
                std::fprintf(stderr, "rtmsk run: %s; stopping the pipeline\n", end_.failure.c_str());
                beginStop();
            }
            return;
        }
    }

    const RunPlan& plan_;
    const PipelineConfig& c_;
    RunSegments& segments_;
    const bool quiet_;
    std::vector<Child> children_;
    bool stopping_ = false, recorderDied_ = false, fifoWarned_ = false;
    std::uint64_t stopStartNs_ = 0, nextHeartbeatCheckNs_ = 0;
    pid_t stoppedHolder_ = 0;
    std::uint64_t stoppedHolderSinceNs_ = 0;
    RunEnd end_;
};

// The run's segments, removed on every way out of runPipeline (an error
// while starting included): only what this run created.
struct SegmentsOfThisRun {
    RunSegments segments;
    ~SegmentsOfThisRun() { segments.unlinkAll(); }
};

}  // namespace

RunSummary runPipeline(const PipelineConfig& config, const RunOptions& options) {
    const bool quiet = options.quiet;
    // First, before anything is created: a Ctrl-C from here on is a stop,
    // never a death that leaves segments behind.
    struct sigaction sa{};
    sa.sa_handler = onSignal;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    PipelineConfig resolved = config;
    resolvePipelineConfig(resolved, "");
    refuseLiveStages(resolved);
    if (resolved.output.newSession) resolved.output.directory = createSessionDirectory(resolved.output.directory);
    claimSessionDirectory(resolved.output.directory, resolved.output.overwrite);
    const RunPlan plan = makeRunPlan(resolved, quiet);
    const std::uint64_t segmentBytes = checkMemory(plan.config, plan.counts);
    if (segmentBytes > (1ull << 30) && !quiet)
        std::fprintf(stderr, "rtmsk run: reserving %.1f GiB of shared memory for channels.capacity = %u (Ctrl-C stops it)...\n",
                     static_cast<double>(segmentBytes) / (1ull << 30), plan.config.channels.capacity);
    // Every frame's rows, as text (about 13 bytes a number): a disk that will not hold half an hour is said at once.
    const FrameCounts& n = plan.counts;
    const double rowBytes = 13.0 * (5 * n.coordinates + kJointLoadValues * n.joints + kMarkerErrorValues + kNumSpans + 2 * n.actuators + 8);
    if (const std::string space = checkRecordingSpace(plan.config.output.directory, plan.driverRateHz * rowBytes); !space.empty() && !quiet)
        std::fprintf(stderr, "rtmsk run: warning: %s\n", space.c_str());
    if (plan.config.realtime.lockMemory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
        std::fprintf(stderr, "rtmsk run: warning: mlockall not permitted (%s)\n", std::strerror(errno));
    SegmentsOfThisRun run;
    createRunSegments(plan, run.segments, [] { return gSignal.load() != 0; });
    if (gSignal.load() != 0) throw Error("stopped while starting (signal " + std::to_string(gSignal.load()) + "): nothing was recorded, and nothing is left in /dev/shm");
    Supervisor supervisor(plan, run.segments, quiet);
    supervisor.createChildren();
    supervisor.startChildren();
    supervisor.watch(options.seconds > 0 ? monotonicNanos() + static_cast<std::uint64_t>(options.seconds * 1e9) : 0);
    return supervisor.finish();
}

}  // namespace rtmsk::pipeline
