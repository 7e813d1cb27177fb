// What every stage shares: channel names, counters, the start-up info, the
// marker binding, the muscles problem.
#include <unistd.h>

#include <algorithm>
#include <memory>

#include "common/error.hpp"
#include "pipeline/registry.hpp"
#include "pipeline/stage.hpp"
#include "shm/clock.hpp"
#include "trial/so_problem.hpp"
#include "parsers/setup/ik_setup.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

const ChannelSpec& findChannel(const std::string& name) {
    for (const ChannelSpec& c : kChannels)
        if (name == c.name) return c;
    throw Error("no pipeline channel '" + name + "'");
}
std::uint32_t getChannelCapacity(const ChannelSpec& spec, std::uint32_t configuredCapacity) {
    const std::uint32_t capacity = configuredCapacity * spec.capacityFactor;
    return spec.kind == ChannelKind::Spsc ? std::min(capacity, kStageRingCapacity) : capacity;
}
std::string getChannelName(const ChannelSpec& spec, int worker) { return spec.perWorker ? spec.name + std::to_string(worker) : spec.name; }
std::string getChannelName(const std::string& name, int worker) { return getChannelName(findChannel(name), worker); }
FrameLayout makeChannelLayout(const std::string& name, const FrameCounts& counts) { return FrameLayout::make(counts, findChannel(name).fields); }
std::string getStatsChannelName(const std::string& role, int index) { return "stats-" + role + (index >= 0 ? std::to_string(index) : std::string()); }

const char* getSpanName(std::uint32_t span) {
    static const std::vector<std::string> names = [] {
        std::vector<std::string> n;
        for (std::uint32_t s = 0; s + 1 < kNumStamps; ++s) n.push_back(std::string(kStampNames[s]) + "_to_" + kStampNames[s + 1]);
        n.push_back("end_to_end");
        return n;
    }();
    return span < names.size() ? names[span].c_str() : "?";
}

std::uint64_t soon() { return monotonicNanos() + kPollNs; }

Stats::Stats(const PipelineConfig& c, const std::string& role, int index, bool announce)
    : slot_(LatestValue<StageStats>::attach(c.instance, getStatsChannelName(role, index), Access::ReadWrite)),
      pid_(static_cast<std::uint64_t>(getpid())),
      pidStartTime_(processStartTime(getpid())) {
    if (!announce) return;
    takeOver();       // a restarted worker continues its predecessor's counts
    slot_.write(s_);  // heartbeat unchanged: not ready yet
}
void Stats::takeOver() {
    slot_.read(s_);
    s_.pid = pid_;
    s_.pidStartTime = pidStartTime_;
}
void Stats::publish() {
    s_.heartbeatNs = monotonicNanos();
    slot_.write(s_);
}
void Stats::publishIfDue() {
    // A clock read (vDSO, no syscall) per frame; a write every kBeatNs, so
    // the heartbeat stays fresh however slow or fast frames come.
    if (monotonicNanos() - s_.heartbeatNs > kBeatNs) publish();
}
bool Stats::countPassedOn(bool end) {
    ++s_.framesIn;
    ++s_.framesOut;
    if (end) finish();
    else publishIfDue();
    return end;
}
void Stats::finish() {
    s_.done = 1;
    publish();
}

StartupInfo readStartupInfo(const PipelineConfig& c) {
    auto slot = LatestValue<PipelineInfo>::attachAnySize(c.instance, channel::kInfo, Access::ReadOnly);
    const std::size_t bytes = slot.getFrameBytes();
    const auto info = allocateSized<PipelineInfo>(bytes);
    if (slot.read(info[0]) == 0) throw Error("the supervisor has not published the pipeline's layout");
    StartupInfo s;
    s.labels = decodePipelineInfo(info[0], bytes);
    s.counts = info[0].counts;
    return s;
}

IkTaskBinding bindDriverMarkers(const PipelineConfig& c, const Model& model, const std::vector<std::string>& driverMarkers) {
    if (driverMarkers.empty()) return {};  // an IMU-only driver: orientation tasks alone
    return bindIkTasks(model, driverMarkers, "driver " + c.driverPlugin, c.ikTasksFile.empty() ? std::vector<IkTaskSpec>{} : readIkTaskSet(c.ikTasksFile));
}

OrientationBinding bindDriverOrientations(const PipelineConfig& c, const Model& model, const std::vector<std::string>& driverSensors) {
    OrientationBinding b;
    for (std::size_t s = 0; s < driverSensors.size(); ++s)
        for (std::size_t i = 0; i < model.imus.size(); ++i)
            if (model.imus[i].name == driverSensors[s]) {
                b.tasks.push_back({static_cast<int>(i), 1.0});
                b.driverSensor.push_back(static_cast<int>(s));
                b.names.push_back(driverSensors[s]);
            }
    if (!driverSensors.empty() && b.tasks.empty())
        throw Error("driver plugin " + c.driverPlugin + " delivers " + std::to_string(driverSensors.size()) + " orientations (" + driverSensors.front() +
                    ", ...) but " + c.modelFile + (model.imus.empty() ? " has no IMUs: calibrate it first (rtmsk imu place)" : " has no IMU of those names"));
    return b;
}

StaticOptimizationProblem makeMuscleProblem(const PipelineConfig& c, const Model& model) {
    StaticOptimizationSettings settings;
    settings.activationExponent = c.activationExponent;
    settings.useMusclePhysiology = c.useMusclePhysiology;
    try {
        return makeStaticOptimizationProblem(model, c.reservesFile.empty() ? std::vector<std::string>{} : std::vector<std::string>{c.reservesFile},
                                             settings);
    } catch (const Error& e) {
        throw Error(c.file + ": 'muscles.enabled': " + e.what());
    }
}

}  // namespace rtmsk::pipeline
