#pragma once
// Every channel of the pipeline, in one place: its name, its kind, which
// arrays its frames carry, and whether each IK worker has its own. The
// supervisor creates and removes exactly these; stages attach by these names.
#include <string>
#include <vector>

#include "rtmsk/frame_layout.hpp"
#include "shm/segment.hpp"

namespace rtmsk::pipeline {

namespace channel {
inline constexpr const char* kMarkers = "markers";      // acquisition -> IK workers (each frame to one worker)
inline constexpr const char* kIk = "ik";                // IK worker w -> sequencer, as "ik<w>"
inline constexpr const char* kSequenced = "sequenced";  // sequencer -> filter, in acquisition order
inline constexpr const char* kFiltered = "filtered";    // filter -> dynamics
inline constexpr const char* kDynamics = "dynamics";    // dynamics -> muscles (with [muscles] only)
inline constexpr const char* kMuscles = "muscles";      // muscles -> joint reactions (with [joint_reactions] only)
inline constexpr const char* kOutput = "output";        // dynamics or muscles -> recorder and every feedback reader
inline constexpr const char* kInfo = "info";            // labels and layouts, written once at start (every reader reads it)
inline constexpr const char* kPlan = "plan";            // the resolved configuration, written once at start (stages read it: run_plan.hpp)
inline constexpr const char* kIkDoorbell = "ik-doorbell";  // rung by every IK worker after it publishes; the sequencer waits on it
inline constexpr const char* kIkPose = "ik-pose";  // IK worker w's latest solution, as "ik-pose<w>": the others' warm start (several workers)
inline constexpr const char* kChainBaton =
    "chain-baton";  // with several workers heading a chain: who runs the stages after IK, and their state
}  // namespace channel

// An IK worker's latest valid solution: its frame's time (s), then every
// coordinate (model units). One writer each (a seqlock is single-writer);
// a worker about to solve a frame starts from the newest of them that is
// not after its frame (IkWorkspace::offerWarmStart).
struct IkPose {
    double time;
    // followed by the coordinates
    static std::uint32_t getBytes(std::uint32_t coordinates) { return 8 * (1 + coordinates); }
    const double* getQ() const { return &time + 1; }
    double* updQ() { return &time + 1; }
};

struct ChannelSpec {
    const char* name;
    shm::ChannelKind kind;
    bool perWorker;               // one per IK worker, named <name><worker>
    std::uint32_t fields;         // fieldBit()s of the arrays its frames carry
    std::uint32_t capacityFactor; // times channels.capacity
};

inline constexpr std::uint32_t kOutputFields = fieldBit(Field::QIk) | fieldBit(Field::Q) | fieldBit(Field::Qd) | fieldBit(Field::Qdd) |
                                               fieldBit(Field::Tau) | fieldBit(Field::PlateLoads) | fieldBit(Field::JointMoment) |
                                               fieldBit(Field::JointCenter) | fieldBit(Field::JointLoads) | fieldBit(Field::Activation) |
                                               fieldBit(Field::ActuatorForce) | fieldBit(Field::PlateBody) | fieldBit(Field::Reactions) |
                                               fieldBit(Field::Contacts) | fieldBit(Field::MarkerFill) | fieldBit(Field::Gait) |
                                               fieldBit(Field::FootLoads) | fieldBit(Field::Markers) | fieldBit(Field::Plates) |
                                               fieldBit(Field::PlateEvents);
// What acquisition measured, carried with its frame to the output.
inline constexpr std::uint32_t kMeasuredFields =
    fieldBit(Field::Markers) | fieldBit(Field::Plates) | fieldBit(Field::MarkerFill) | fieldBit(Field::PlateEvents);
inline constexpr ChannelSpec kChannels[] = {
    {channel::kMarkers, shm::ChannelKind::WorkQueue, false,
     fieldBit(Field::Markers) | fieldBit(Field::Plates) | fieldBit(Field::Orientations) | fieldBit(Field::MarkerFill) |
         fieldBit(Field::PlateEvents), 1},
    // The measured markers and plates travel with their frame to the output, for readers that show or use them (rtmsk view's 3D).
    {channel::kIk, shm::ChannelKind::Spsc, true, kMeasuredFields | fieldBit(Field::QIk), 1},
    {channel::kSequenced, shm::ChannelKind::Spsc, false, kMeasuredFields | fieldBit(Field::QIk), 1},
    {channel::kFiltered, shm::ChannelKind::Spsc, false, kOutputFields, 1},
    {channel::kDynamics, shm::ChannelKind::Spsc, false, kOutputFields, 1},
    {channel::kMuscles, shm::ChannelKind::Spsc, false, kOutputFields, 1},
    // Readers of the output may lag: a longer ring gives them more slack before they are lapped.
    {channel::kOutput, shm::ChannelKind::Broadcast, false, kOutputFields, 4},
};

// Slots of the channel: channels.capacity (times its factor) for the markers
// queue and the output ring, whose slack is what a burst or a lagging reader
// needs; at most kStageRingCapacity for the rings between stages (below).
std::uint32_t getChannelCapacity(const ChannelSpec& spec, std::uint32_t configuredCapacity);
// A ring between two stages needs no depth: when its reader stalls, the
// writer waits for room and the stall backs up into the markers queue, which
// holds channels.capacity frames, so nothing is dropped sooner. And it must
// stay short: each frame takes the next slot, and a slot last touched
// thousands of frames ago has lost its cache lines and its page's TLB entry
// (at 200 Hz with 4096 slots the filter took 21 us a frame instead of 5;
// `rtmsk latency`). The queue and the output ring keep their depth and warm
// their next slot instead (shm::warmSlot); a ring between stages of one
// process could not, its next stage running right after the publish.
inline constexpr std::uint32_t kStageRingCapacity = 16;

const ChannelSpec& findChannel(const std::string& name);
// The segment's channel name: "ik3" for worker 3 of a per-worker channel.
std::string getChannelName(const ChannelSpec& spec, int worker = -1);
std::string getChannelName(const std::string& name, int worker = -1);
FrameLayout makeChannelLayout(const std::string& name, const FrameCounts& counts);
std::string getStatsChannelName(const std::string& role, int index = -1);

}  // namespace rtmsk::pipeline
