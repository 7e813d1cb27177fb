#include "pipeline/registry.hpp"

#include <signal.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "common/error.hpp"

namespace rtmsk::pipeline {

const std::vector<StageSpec>& getStageRegistry() {
    static const std::vector<StageSpec> registry = {
        {"acquisition", nullptr, channel::kMarkers, Stamp::Count, Stamp::Acquired, false, false, &makeAcquisition},
        {"ik", channel::kMarkers, channel::kIk, Stamp::IkStart, Stamp::IkEnd, true, true, &makeIkWorker},
        {"sequencer", channel::kIk, channel::kSequenced, Stamp::Count, Stamp::Sequenced, false, false, &makeSequencer},
        {"filter", channel::kSequenced, channel::kFiltered, Stamp::Count, Stamp::Filtered, false, true, &makeFilter},
        {"dynamics", channel::kFiltered, channel::kOutput, Stamp::Count, Stamp::IdDone, false, true, &makeDynamics},
        {"recorder", channel::kOutput, nullptr, Stamp::Count, Stamp::Count, false, false, &makeRecorder},
    };
    return registry;
}

const StageSpec& findStage(const std::string& role) {
    std::string known;
    for (const StageSpec& s : getStageRegistry()) {
        if (role == s.role) return s;
        known += (known.empty() ? "" : ", ") + std::string(s.role);
    }
    throw Error("unknown pipeline stage '" + role + "' (stages: " + known + ")");
}

const StageSpec& getSourceStage() {
    for (const StageSpec& s : getStageRegistry())
        if (!s.input) return s;
    throw Error("the stage registry has no source");
}

int countInstances(const StageSpec& spec, const PipelineConfig& config) { return spec.perWorker ? config.ikWorkers : 1; }
int countInstances(const ChannelSpec& spec, const PipelineConfig& config) { return spec.perWorker ? config.ikWorkers : 1; }
std::string getStatsChannelName(const StageSpec& spec, int instance) { return getStatsChannelName(spec.role, spec.perWorker ? instance : -1); }

std::vector<std::string> listRunSegments(const PipelineConfig& c) {
    std::vector<std::string> names;
    for (const ChannelSpec& spec : kChannels)
        for (int w = 0; w < countInstances(spec, c); ++w) names.push_back(getChannelName(spec, w));
    for (const StageSpec& spec : getStageRegistry())
        for (int i = 0; i < countInstances(spec, c); ++i) names.push_back(getStatsChannelName(spec, i));
    names.emplace_back(channel::kInfo);
    names.emplace_back(channel::kIkDoorbell);
    return names;
}

void unlinkRunSegments(const PipelineConfig& c) {
    for (const std::string& name : listRunSegments(c)) shm::Segment::unlinkName(c.instance, name);
}

bool isStageProcessAlive(const StageStats& s) {
    return s.pid > 0 && shm::isProcessAlive(static_cast<pid_t>(s.pid)) && shm::processStartTime(static_cast<pid_t>(s.pid)) == s.pidStartTime;
}

namespace {
std::atomic<bool> gStop{false};
void onTerm(int) { gStop.store(true); }

// The statistics of every instance of the stages that feed `spec`, read-only.
std::vector<shm::LatestValue<StageStats>> attachUpstreamStats(const StageSpec& spec, const PipelineConfig& c) {
    std::vector<shm::LatestValue<StageStats>> up;
    if (!spec.input) return up;
    for (const StageSpec& s : getStageRegistry())
        if (s.output && std::string(s.output) == spec.input)
            for (int i = 0; i < countInstances(s, c); ++i)
                up.push_back(shm::LatestValue<StageStats>::attach(c.instance, getStatsChannelName(s, i)));
    return up;
}

// Every stage feeding this one has ended or is gone (died, killed in a stop).
bool isUpstreamFinished(std::vector<shm::LatestValue<StageStats>>& upstream) {
    for (auto& slot : upstream) {
        StageStats s{};
        slot.read(s);
        if (!s.done && isStageProcessAlive(s)) return false;
    }
    return true;
}

// The sink, once the supervisor is gone: waits (bounded) for the other
// stages to exit, then removes the run's segments, since nobody else will.
void cleanUpAfterSupervisor(const PipelineConfig& c) {
    const std::uint64_t deadline = shm::monotonicNanos() + 2'000'000'000ull;
    for (const StageSpec& spec : getStageRegistry())
        for (int i = 0; i < countInstances(spec, c); ++i) {
            if (!spec.output) continue;  // ourselves
            try {
                auto slot = shm::LatestValue<StageStats>::attach(c.instance, getStatsChannelName(spec, i));
                StageStats s{};
                while (slot.read(s), isStageProcessAlive(s) && shm::monotonicNanos() < deadline) usleep(5000);
            } catch (const std::exception&) {
            }
        }
    unlinkRunSegments(c);
}
}  // namespace

int runStage(const std::string& role, const PipelineConfig& config, int index, pid_t supervisor) {
    const StageSpec& spec = findStage(role);
    // A dead supervisor must stop us: the kernel sends SIGTERM when it dies;
    // the check after it covers a supervisor that died before the prctl.
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    signal(SIGTERM, onTerm);
    sigset_t term;  // blocked by the supervisor until now (see spawn): a stop that came early is handled here
    sigemptyset(&term);
    sigaddset(&term, SIGTERM);
    sigprocmask(SIG_UNBLOCK, &term, nullptr);
    signal(SIGINT, SIG_IGN);  // the supervisor decides when to stop
    const auto isSupervisorGone = [&] { return supervisor > 0 && getppid() != supervisor; };
    if (isSupervisorGone()) gStop.store(true);
    if (config.lockMemory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
        std::fprintf(stderr, "rtmsk %s: warning: mlockall failed (%s); memory may page\n", role.c_str(), std::strerror(errno));
    const StartupInfo startup = readStartupInfo(config);
    const StageContext context{config, startup, spec.perWorker ? index : -1, gStop};
    const std::unique_ptr<Stage> stage = spec.make(context);
    auto upstream = attachUpstreamStats(spec, config);
    const auto finishAfterSupervisor = [&] {
        if (!spec.output && isSupervisorGone()) cleanUpAfterSupervisor(config);
    };
    // A stop drains: the source ends the stream; every other stage goes on
    // until its input is empty and everything upstream has finished.
    bool upstreamFinished = false;
    std::uint64_t nextCheckNs = 0;
    for (;;) {
        const Stage::Step step = stage->step();
        if (step == Stage::Step::Ended) {
            finishAfterSupervisor();
            return 0;
        }
        if (step != Stage::Step::Idle) continue;
        // Idle: the moment for checks that cost syscalls.
        if (!gStop.load() && shm::monotonicNanos() > nextCheckNs) {
            nextCheckNs = shm::monotonicNanos() + kPollNs;
            if (isSupervisorGone()) gStop.store(true);
        }
        if (!gStop.load() || !spec.input) continue;
        // Finished upstream, then one more idle step: nothing arrived in between.
        if (upstreamFinished) {
            stage->finishWithoutEndFrame();
            finishAfterSupervisor();
            return 0;
        }
        upstreamFinished = isUpstreamFinished(upstream);
    }
}

int getFifoPriority(const PipelineConfig& c, const StageSpec& spec) {
    if (c.fifoPriority <= 0) return 0;
    if (!spec.output) return std::max(1, c.fifoPriority - 1);
    const auto& stages = getStageRegistry();
    int position = 0;
    for (const StageSpec& s : stages) {
        if (&s == &spec) break;
        ++position;
    }
    return std::min(99, c.fifoPriority + position);
}

}  // namespace rtmsk::pipeline
