#include "pipeline/registry.hpp"

#include <signal.h>
#include <sys/mman.h>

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
        {"filter", channel::kSequenced, channel::kFiltered, Stamp::Count, Stamp::Filtered, false, false, &makeFilter},
        {"dynamics", channel::kFiltered, channel::kOutput, Stamp::Count, Stamp::IdDone, false, false, &makeDynamics},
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

namespace {
std::atomic<bool> gStop{false};
void onTerm(int) { gStop.store(true); }
}  // namespace

int runStage(const std::string& role, const PipelineConfig& config, int index) {
    const StageSpec& spec = findStage(role);
    signal(SIGTERM, onTerm);
    signal(SIGINT, SIG_IGN);  // the supervisor decides when to stop
    if (config.lockMemory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
        std::fprintf(stderr, "rtmsk %s: warning: mlockall failed (%s); memory may page\n", role.c_str(), std::strerror(errno));
    const StartupInfo startup = readStartupInfo(config);
    const StageContext context{config, startup, spec.perWorker ? index : -1, gStop};
    const std::unique_ptr<Stage> stage = spec.make(context);
    for (;;) {
        const Stage::Step step = stage->step();
        if (step == Stage::Step::Ended) return 0;
        if (step == Stage::Step::Idle && gStop.load() && spec.input) return 0;  // the source drains on stop; the others are told to go
    }
}

}  // namespace rtmsk::pipeline
