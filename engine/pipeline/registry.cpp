#include "pipeline/registry.hpp"

#include <dlfcn.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <optional>

#include "common/cpus.hpp"
#include "common/error.hpp"
#include "shm/baton.hpp"

namespace rtmsk::pipeline {

const std::vector<StageSpec>& getStageRegistry() {
    static const std::vector<StageSpec> registry = {
        {"acquisition", nullptr, channel::kMarkers, false, false, &makeAcquisition},
        {"ik", channel::kMarkers, channel::kIk, true, true, &makeIkWorker},
        {"sequencer", channel::kIk, channel::kSequenced, false, true, &makeSequencer},
        {"filter", channel::kSequenced, channel::kFiltered, false, true, &makeFilter},
        {"dynamics", channel::kFiltered, channel::kDynamics, false, true, &makeDynamics},
        {"muscles", channel::kDynamics, channel::kMuscles, false, true, &makeMuscles,
         [](const PipelineConfig& c) { return c.muscles.enabled; }},
        {"joint_reactions", channel::kMuscles, channel::kOutput, false, true, &makeJointReactions,
         [](const PipelineConfig& c) { return c.jointReactions.enabled; }},
        {"recorder", channel::kOutput, nullptr, false, false, &makeRecorder},
    };
    return registry;
}

namespace {
std::size_t getPathPosition(const StageSpec& spec) { return static_cast<std::size_t>(&spec - getStageRegistry().data()); }
// "sequencer+filter+dynamics": a process's name, `rtmsk __stage <name>`.
std::string joinRoles(const std::vector<std::string>& roles) {
    std::string name;
    for (const std::string& r : roles) name += (name.empty() ? "" : "+") + r;
    return name;
}
}  // namespace

bool isStageEnabled(const StageSpec& spec, const PipelineConfig& c) { return !spec.isEnabled || spec.isEnabled(c); }

const char* getOutput(const StageSpec& spec, const PipelineConfig& c) {
    const auto& registry = getStageRegistry();
    const char* output = spec.output;
    for (std::size_t k = getPathPosition(spec) + 1; k < registry.size() && !isStageEnabled(registry[k], c); ++k)
        output = registry[k].output;
    return output;
}

std::vector<const StageSpec*> getEnabledStages(const PipelineConfig& c) {
    std::vector<const StageSpec*> stages;
    for (const StageSpec& s : getStageRegistry())
        if (isStageEnabled(s, c)) stages.push_back(&s);
    return stages;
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

std::string ProcessSpec::getName() const { return joinRoles(getRoles()); }
std::vector<std::string> ProcessSpec::getRoles() const {
    std::vector<std::string> roles;
    for (const StageSpec* s : stages) roles.emplace_back(s->role);
    return roles;
}

bool ProcessSpec::isRestartedOnCrash() const {
    return std::all_of(stages.begin(), stages.end(), [](const StageSpec* s) { return s->restartOnCrash; });
}

int ProcessSpec::getCpu(const PipelineConfig& c, int index) const {
    for (const StageSpec* s : stages)
        if (const int cpu = c.cpus.get(s->role, index); cpu >= 0) return cpu;
    return -1;
}

std::vector<std::vector<std::string>> getNamedLayout(const std::string& name, const PipelineConfig& c) {
    // Checked as a list in the file is.
    const auto running = [&](std::vector<std::string> roles) {
        roles.erase(std::remove_if(roles.begin(), roles.end(), [&](const std::string& r) { return !isStageEnabled(findStage(r), c); }), roles.end());
        checkChain(roles, c);
        return std::vector<std::vector<std::string>>{roles};
    };
    if (name == "isolated") return {};
    if (name == "fused") return running({"sequencer", "filter", "dynamics", "muscles", "joint_reactions"});
    if (name == "fused_with_recorder") return running({"sequencer", "filter", "dynamics", "muscles", "joint_reactions", "recorder"});
    if (name == "fused_with_ik" && c.ik.workers > 1) {
        // The stages after IK pass between the workers' processes; muscles (its warm start) and what follows it stay in one process.
        auto chains = running({"ik", "sequencer", "filter", "dynamics"});
        if (c.muscles.enabled && c.jointReactions.enabled) chains.push_back(running({"muscles", "joint_reactions"}).front());
        return chains;
    }
    if (name == "fused_with_ik") return running({"ik", "sequencer", "filter", "dynamics", "muscles", "joint_reactions"});
    throw Error("no layout named \"" + name +
                "\" (layouts: \"isolated\", \"fused\", \"fused_with_recorder\", \"fused_with_ik\", or a list of chains such as "
                "[\"sequencer+filter+dynamics\"])");
}

void checkChain(const std::vector<std::string>& roles, const PipelineConfig& c) {
    const std::string chain = joinRoles(roles);
    if (roles.empty() || roles.front().empty()) throw Error("an empty chain of stages");
    const StageSpec* previous = nullptr;
    for (const std::string& role : roles) {
        const StageSpec& spec = findStage(role);
        // The worker's process may go on with the frame it solved (no
        // hand-off to the sequencer); with several, the stages after IK pass
        // between their processes (isHandedOver), and only state that can
        // move may be among them.
        if (spec.perWorker && previous)
            throw Error("chain \"" + chain + "\": " + role + " runs one process per IK worker and cannot follow another stage in a chain");
        const bool handedOver = previous && handsOverWhatFollows(findStage(roles.front()), c);
        if (handedOver && (!spec.output || std::string(spec.role) == "muscles"))
            throw Error("chain \"" + chain + "\": with ik.workers = " + std::to_string(c.ik.workers) +
                        " the stages after IK pass between the workers' processes, and " + role +
                        (spec.output ? " keeps its solver's warm start in its process" : " writes its files from one process") +
                        ": run it in a process of its own");
        if (!isStageEnabled(spec, c)) throw Error("chain \"" + chain + "\": " + role + " does not run in this configuration");
        const auto& registry = getStageRegistry();
        std::size_t expected = previous ? getPathPosition(*previous) + 1 : 0;
        while (previous && expected < registry.size() && !isStageEnabled(registry[expected], c)) ++expected;  // left out: skipped
        if (previous && getPathPosition(spec) != expected)
            throw Error("chain \"" + chain + "\": " + role + " does not follow " + previous->role +
                        " on the path; a process hosts consecutive stages, in path order");
        previous = &spec;
    }
}

ProcessSpec parseProcessName(const std::string& name, const PipelineConfig& c) {
    ProcessSpec p;
    std::vector<std::string> roles;
    for (std::size_t begin = 0;;) {
        const std::size_t plus = name.find('+', begin);
        roles.push_back(name.substr(begin, plus == std::string::npos ? std::string::npos : plus - begin));
        if (plus == std::string::npos) break;
        begin = plus + 1;
    }
    checkChain(roles, c);
    for (const std::string& role : roles) p.stages.push_back(&findStage(role));
    return p;
}

std::vector<ProcessSpec> getProcessLayout(const PipelineConfig& c) {
    std::vector<ProcessSpec> layout;
    for (const StageSpec* stage : getEnabledStages(c)) {
        const StageSpec& spec = *stage;
        const auto chain = std::find_if(c.layout.chains.begin(), c.layout.chains.end(), [&](const std::vector<std::string>& roles) {
            return std::find(roles.begin(), roles.end(), spec.role) != roles.end();
        });
        if (chain == c.layout.chains.end()) {
            layout.push_back(ProcessSpec{{&spec}});
        } else if (chain->front() == spec.role) {  // the rest of the chain is in this process
            ProcessSpec p;
            for (const std::string& role : *chain) p.stages.push_back(&findStage(role));
            layout.push_back(std::move(p));
        }
    }
    return layout;
}

bool handsOverWhatFollows(const StageSpec& head, const PipelineConfig& c) { return head.perWorker && c.ik.workers > 1; }
bool isHandedOver(const ProcessSpec& p, const PipelineConfig& c) { return p.stages.size() > 1 && handsOverWhatFollows(p.getHead(), c); }
std::uint32_t getHandoverStateBytes(const ProcessSpec& p) {
    return kHandoverRegionBytes * static_cast<std::uint32_t>(p.stages.size());  // the header takes the head's region
}

int countInstances(const StageSpec& spec, const PipelineConfig& config) { return spec.perWorker ? config.ik.workers : 1; }
int countInstances(const ChannelSpec& spec, const PipelineConfig& config) { return spec.perWorker ? config.ik.workers : 1; }
bool isChannelUsed(const ChannelSpec& spec, const PipelineConfig& c) {
    for (const StageSpec* s : getEnabledStages(c))
        if (s->input && std::string(s->input) == spec.name) return true;
    return false;
}
std::string getStatsChannelName(const StageSpec& spec, int instance) { return getStatsChannelName(spec.role, spec.perWorker ? instance : -1); }

int getFifoPriority(const PipelineConfig& c, const StageSpec& spec) {
    if (c.realtime.fifoPriority <= 0) return 0;
    if (!spec.output) return std::max(1, c.realtime.fifoPriority - 1);
    return std::min(99, c.realtime.fifoPriority + static_cast<int>(getPathPosition(spec)));
}

std::uint64_t getSpinBudgetNs(const PipelineConfig& c, int cpu, const std::set<int>& isolated) {
    if (c.realtime.spinUs >= 0) return static_cast<std::uint64_t>(c.realtime.spinUs * 1000);
    return cpu >= 0 && isolated.count(cpu) ? shm::kOwnCoreSpinNs : shm::kSharedCoreSpinNs;
}

int getFifoPriority(const PipelineConfig& c, const ProcessSpec& process) {
    int priority = 0;
    for (const StageSpec* s : process.stages) priority = std::max(priority, getFifoPriority(c, *s));
    return priority;
}

}  // namespace rtmsk::pipeline
