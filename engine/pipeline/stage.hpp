#pragma once
// A pipeline stage: an object built once (it loads the model, attaches its
// channels, sizes every buffer) whose step() then handles at most one frame
// and allocates nothing. Which process runs which stages is configuration
// (layout.processes, registry.hpp ProcessSpec), not the stage's business:
// a stage only learns whether its feeder runs in its own process.
#include <atomic>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/channels.hpp"
#include "pipeline/config.hpp"
#include "pipeline/run_plan.hpp"
#include "pipeline/stats.hpp"
#include "rtmsk/pipeline_info.hpp"
#include "shm/latest_value.hpp"
#include "shm/spsc_ring.hpp"
#include "shm/wait.hpp"
#include "algorithm/static_optimization.hpp"
#include "trial/ik_tasks.hpp"
#include "trial/gait_events.hpp"
#include "trial/joint_reactions.hpp"

namespace rtmsk::pipeline {

// What every stage knows at start: the run plan the supervisor published
// (its configuration, labels and frame sizes, the one model file).
struct StageContext {
    const RunPlan& plan;
    const PipelineConfig& config;  // plan.config
    int index;                             // instance of a per-worker stage, else -1
    const std::atomic<bool>& stopRequested;  // the process was asked to stop (only the source acts on it)
    // The stage before it runs in the same process and steps it right after
    // handing a frame on: its step() must not wait for input (nothing can
    // arrive while it waits), and an idle step is no moment for a heartbeat.
    bool fedInProcess = false;
    // The stage runs in every IK worker's process in turn (several workers
    // heading one chain, registry.hpp isHandedOver): whichever worker holds
    // the chain's baton steps it. Its constructor touches nothing shared (no
    // restart bookkeeping, no counters published); takeOver() picks it up.
    bool handedOver = false;
};

class Stage {
public:
    enum class Step { Progress, Idle, Ended };
    virtual ~Stage() = default;
    // Waits a bounded time (kPollNs) for one frame and handles it.
    virtual Step step() = 0;
    // The stream ended without an end-of-stream frame (a stage upstream died
    // or was killed during a stop) and the input is drained: finish what this
    // stage owns (the recorder writes complete files).
    virtual void finishWithoutEndFrame() {}

    // A handed-over stage (StageContext::handedOver). The bytes of state it
    // carries to the next process, fixed once it is built.
    virtual std::size_t getHandoverBytes() const { return 0; }
    // [rt] This process takes the stage over from another: it continues after
    // the last frame in its output, from `state` (what the last holder's
    // handOver wrote), or afresh (nullptr: nobody ran it yet, or, `lost`,
    // its last holder died with it: counted as after a restart).
    virtual void takeOver(const std::byte* /*state*/, bool /*lost*/) {}
    // [rt] Before this process lets the stage go: its state, getHandoverBytes() bytes.
    virtual void handOver(std::byte* /*state*/) {}
    // [rt] A handed-over chain's first stage: whether a step now would find
    // input (a holder re-checks after letting the baton go, for frames that
    // a worker which found it held left behind).
    virtual bool hasInput() { return false; }
};

// Waits wake at least this often, so a stage notices a stop request.
inline constexpr std::uint64_t kPollNs = 50'000'000;
// While stopping, a stage waits at most this long for room downstream before
// it drops the frame: a dead stage downstream must not hold the stop up.
inline constexpr std::uint64_t kStopDrainNs = 500'000'000;
std::uint64_t soon();

// Claims a slot for the next frame: waits while the pipeline runs, but gives
// up (nullptr) once a stop has waited kStopDrainNs for a stage that no longer reads.
template <class Channel>
auto claimUnlessStopping(Channel& channel, shm::WaitStrategy wait, const std::atomic<bool>& stop) -> decltype(channel.tryClaim()) {
    std::uint64_t giveUpAt = 0;
    for (;;) {
        if (auto* slot = channel.claim(wait, soon())) return slot;
        if (!stop.load()) continue;
        const std::uint64_t now = shm::monotonicNanos();
        if (!giveUpAt) giveUpAt = now + kStopDrainNs;
        else if (now > giveUpAt) return nullptr;
    }
}
// How a stage on the latency path waits for its next frame or a free slot.
inline shm::WaitStrategy getHotWait(const PipelineConfig& c) { return c.realtime.busySpin ? shm::WaitStrategy::BusySpin : shm::WaitStrategy::SpinThenFutex; }

// A stage's counters, published so the supervisor and `rtmsk top` see them.
class Stats {
public:
    // Continues a predecessor's counts (a restarted worker) and announces this
    // process's pid at once, before the stage is ready.
    // announce = false (a handed-over stage): nothing is written until takeOver().
    Stats(const PipelineConfig& c, const std::string& role, int index, bool announce = true);
    // [rt] Continues the counts the last process to run the stage published (handed over).
    void takeOver();
    StageStats& upd() { return s_; }
    void publish();
    // Publishes when the last publication is older than kBeatNs.
    void publishIfDue();
    static constexpr std::uint64_t kBeatNs = 100'000'000;
    // One frame in and out of a one-to-one stage; true at the end of the stream.
    bool countPassedOn(bool end);
    void finish();

private:
    shm::LatestValue<StageStats> slot_;
    const std::uint64_t pid_, pidStartTime_;  // read once: takeOver() makes no syscall
    StageStats s_{};
};

// An idle step's heartbeat: a stage that waited for input publishes at once
// (its wait timed out, kPollNs); a stage fed in its own process is idle after
// every frame and publishes only when due.
inline void idleBeat(Stats& stats, bool fedInProcess) {
    if (fedInProcess) stats.publishIfDue();
    else stats.publish();
}

// [rt] The next frame of a one-to-one stage's input ring (filter, dynamics,
// muscles), left in the ring for the caller to release: it waits (bounded)
// unless the stage is fed in its own process. No frame: `step` is Idle,
// after the heartbeat. A frame the stage this one replaced already passed
// on (sequence below `passedOn`, after a restart): released, `step` is Progress.
struct InputFrame {
    const FrameHeader* frame;  // nullptr: return `step`
    Stage::Step step;
};
inline InputFrame peekInput(shm::SpscRing<FrameHeader>& in, shm::WaitStrategy wait, bool fedInProcess, Stats& stats, std::uint64_t passedOn) {
    const FrameHeader* f = fedInProcess ? in.tryPeek() : in.peek(wait, soon());
    if (!f) {
        idleBeat(stats, fedInProcess);
        return {nullptr, Stage::Step::Idle};
    }
    if (!(f->flags & kEndOfStream) && f->sequence < passedOn) {
        in.release();
        return {nullptr, Stage::Step::Progress};
    }
    return {f, Stage::Step::Progress};
}

// The marker tasks the driver's markers feed, identical in acquisition and
// every IK worker; refuses a marker set that does not match the model.
IkTaskBinding bindDriverMarkers(const RunPlan& plan, const Model& model, const std::vector<std::string>& driverMarkers);
// The orientation tasks of a driver's sensors: each driver sensor the model
// has an IMU of that name for, in driver order (weight 1), and where each
// comes from in the driver's array. Throws when the driver delivers
// orientations the model cannot track at all.
struct OrientationBinding {
    std::vector<OrientationTask> tasks;
    std::vector<int> driverSensor;  // per task
    std::vector<std::string> names;  // per task
};
OrientationBinding bindDriverOrientations(const RunPlan& plan, const Model& model, const std::vector<std::string>& driverSensors);

// [muscles]: the model's muscles and actuators and the reserves file's, with
// the file's settings; refuses (naming it) what static optimisation cannot model.
StaticOptimizationProblem makeMuscleProblem(const RunPlan& plan, const Model& model);

// [joint_reactions]: the reactions to report, bound to the model, with the
// muscles stage's reserves applied by force; refuses (naming the key) what
// does not fit the model.
JointReactionProblem makeJointReactionProblem(const RunPlan& plan, const Model& model);
std::vector<KneeContactSpec> makeKneeContacts(const RunPlan& plan, const Model& model);

// [rt] Plate p's filtered load (6 values of Field::PlateLoads: force and
// moment about the ground origin) as applied to `body`: zero below
// loads.min_load_n of upward push. The dynamics stage's rule, and so every
// stage after it that applies the plates (joint reactions).
AppliedLoad makeAppliedPlateLoad(const PipelineConfig& c, int body, const double* plateLoad, const Eigen::Vector3d& up);
// [rt] What acquisition measured (kMeasuredFields: markers, plates, which
// markers gap filling placed, the plates' contact events), copied from a
// frame of one channel to one of the next, as it came.
void copyMeasuredFields(const FrameLayout& inLayout, const FrameHeader& in, const FrameLayout& outLayout, FrameHeader& out);

// [rt] A frame's predicted foot loads (Field::FootLoads, loads.source =
// "predicted") as loads on the feet's calcn bodies, appended; a foot whose
// load is NaN or nothing is left out.
void appendPredictedFootLoads(const FrameLayout& layout, const FrameHeader& frame, const GaitFeet& feet, std::vector<AppliedLoad>& loads);

}  // namespace rtmsk::pipeline
