#pragma once
// A pipeline stage: an object built once (it loads the model, attaches its
// channels, sizes every buffer) whose step() then handles at most one frame
// and allocates nothing. Which process runs which stages is the runner's
// business (today: one stage per process), not the stage's.
#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/channels.hpp"
#include "pipeline/config.hpp"
#include "pipeline/stats.hpp"
#include "rtmsk/pipeline_info.hpp"
#include "shm/latest_value.hpp"
#include "shm/wait.hpp"
#include "tools/ik_tool.hpp"

namespace rtmsk::pipeline {

// What every stage knows at start: the configuration and the frame sizes and
// labels the supervisor fixed and published in the info segment.
struct StartupInfo {
    Labels labels;
    FrameCounts counts;  // labels.markers are the marker tasks, in Field::Markers order
};
StartupInfo readStartupInfo(const PipelineConfig& config);

struct StageContext {
    const PipelineConfig& config;
    const StartupInfo& startup;
    int index;                             // instance of a per-worker stage, else -1
    const std::atomic<bool>& stopRequested;  // the process was asked to stop (only the source acts on it)
};

class Stage {
public:
    enum class Step { Progress, Idle, Ended };
    virtual ~Stage() = default;
    // Waits a bounded time (kPollNs) for one frame and handles it.
    virtual Step step() = 0;
};

// Waits wake at least this often, so a stage notices a stop request.
inline constexpr std::uint64_t kPollNs = 50'000'000;
std::uint64_t soon();
// How a stage on the latency path waits for its next frame or a free slot.
inline shm::WaitStrategy getHotWait(const PipelineConfig& c) { return c.busySpin ? shm::WaitStrategy::BusySpin : shm::WaitStrategy::SpinThenFutex; }

// A stage's counters, published so the supervisor and `rtmsk top` see them.
class Stats {
public:
    Stats(const PipelineConfig& c, const std::string& role, int index);
    StageStats& upd() { return s_; }
    void publish();
    // One frame in and out of a one-to-one stage; true at the end of the stream.
    bool countPassedOn(bool end);
    void finish();

private:
    shm::LatestValue<StageStats> slot_;
    StageStats s_{};
};

// The marker tasks the driver's markers feed, identical in acquisition and
// every IK worker; refuses a marker set that does not match the model.
IkTrialBinding bindDriverMarkers(const PipelineConfig& c, const Model& model, const std::vector<std::string>& driverMarkers);

}  // namespace rtmsk::pipeline
