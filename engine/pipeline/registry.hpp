#pragma once
// The pipeline's stages as data, in path order. The supervisor's children,
// their start order, pinning keys, statistics and clean-up, the config's
// `cpus.*` keys, the processes of each layout and the FIFO priorities all
// derive from this table: adding a stage is one entry here, one file in
// stages/ and, if it stamps frames, one Stamp (rtmsk/frame_layout.hpp).
#include <sys/types.h>

#include <memory>
#include <set>
#include <string>
#include <vector>

#include "pipeline/stage.hpp"

namespace rtmsk::pipeline {

struct StageSpec {
    const char* role;         // `rtmsk __stage <role>`, stats "stats-<role>", config key cpus.<role>
    const char* input;        // channel it consumes (channels.hpp), nullptr for the source
    const char* output;       // channel it produces, nullptr for the sink
    bool perWorker;           // one instance per IK worker (ik.workers)
    bool restartOnCrash;      // the supervisor restarts it after a crash (IK: its frame is counted lost;
                              // sequencer, filter, dynamics, muscles: the replacement continues after their last output)
    std::unique_ptr<Stage> (*make)(const StageContext&);
    // A stage the configuration may leave out (nullptr: always runs). Left
    // out, the stage before it produces what it would have (getOutput).
    bool (*isEnabled)(const PipelineConfig&) = nullptr;
};

const std::vector<StageSpec>& getStageRegistry();
bool isStageEnabled(const StageSpec& spec, const PipelineConfig& config);
// The channel the stage produces in this configuration: its own output, or,
// where the stages after it are left out, the last of theirs (dynamics
// writes the output ring itself without [muscles]); nullptr for the sink.
const char* getOutput(const StageSpec& spec, const PipelineConfig& config);
// The stages of this configuration, in path order.
std::vector<const StageSpec*> getEnabledStages(const PipelineConfig& config);

// One process of a run: a chain of consecutive stages (layout.processes) or a
// single stage. The process steps its first stage, which waits for input, and
// passes each frame it hands on through the rest of the chain at once, by
// direct call, in the same thread: no wake-up between them. The frame still
// goes through the shm channel between two chained stages (one copy, well
// under a microsecond), so a restarted chain resumes exactly as a restarted
// stage does and `rtmsk top` counts each stage as in the isolated layout.
struct ProcessSpec {
    std::vector<const StageSpec*> stages;  // in path order
    // "sequencer+filter+dynamics": `rtmsk __stage <name>`, and the name in messages.
    std::string getName() const;
    std::vector<std::string> getRoles() const;
    const StageSpec& getHead() const { return *stages.front(); }
    // Restarted after a crash as a unit, when every stage in it may be.
    bool isRestartedOnCrash() const;
    // Pinned where any of its stages is (config validation refuses two different CPUs).
    int getCpu(const PipelineConfig& config, int index) const;
};
// A chain headed by IK with several workers: each worker's process hosts
// the stages after IK too, and whichever worker finished the next frame in
// order runs them, holding the chain's baton (shm/baton.hpp; channel
// kChainBaton), their state passed on with it (Stage::takeOver).
bool isHandedOver(const ProcessSpec& process, const PipelineConfig& config);
// The rule under it: the stages after `head` in its chain are handed over
// (a per-worker head, with several workers).
bool handsOverWhatFollows(const StageSpec& head, const PipelineConfig& config);
// The baton's state block: a header (ChainHandover in registry.cpp), then a
// region of kHandoverRegionBytes for each stage after the head.
inline constexpr std::uint32_t kHandoverRegionBytes = 64 * 1024;
std::uint32_t getHandoverStateBytes(const ProcessSpec& process);
// Every process of the run, in path order, each chain as layout.processes names it.
std::vector<ProcessSpec> getProcessLayout(const PipelineConfig& config);
// The process `rtmsk __stage <name>` runs; throws naming the known roles.
ProcessSpec parseProcessName(const std::string& name, const PipelineConfig& config);
// The stages layout.processes = <name> fuses ("isolated", "fused",
// "fused_with_recorder", "fused_with_ik": the IK worker's process goes on
// with the frame, with several workers the one holding the baton, the
// muscles stage then a process of its own) in this configuration (a stage
// it leaves out is left out of the chain), each chain a list of roles;
// throws for another name, or for a chain checkChain refuses.
std::vector<std::vector<std::string>> getNamedLayout(const std::string& name, const PipelineConfig& config);
// Refuses (an Error naming the chain and why) a chain of stages that cannot
// share one process: unknown, per-worker but not at its head, left out by
// the configuration, out of path order or not consecutive among the stages
// that run, or, handed over between several workers, a stage whose state
// cannot move (muscles, recorder).
void checkChain(const std::vector<std::string>& roles, const PipelineConfig& config);
// Throws naming the known roles when there is no such stage.
const StageSpec& findStage(const std::string& role);
// The role of the stage without input.
const StageSpec& getSourceStage();
int countInstances(const StageSpec& spec, const PipelineConfig& config);
// With realtime.fifo_priority = p: SCHED_FIFO priorities graded along the
// path, p for the source and one more for each stage after it, so a stage
// further along (holding a frame that is nearly done) preempts one that
// would start a new frame; the sink (the recorder, off the critical path)
// one below p. 0 when fifo_priority is off.
int getFifoPriority(const PipelineConfig& config, const StageSpec& spec);
// How long a process spins (realtime.wait = "sleep") before it sleeps:
// realtime.spin_us if set; else longer on a core of its own (pinned to an
// isolated CPU: shm::kOwnCoreSpinNs) than on a shared one (kSharedCoreSpinNs).
std::uint64_t getSpinBudgetNs(const PipelineConfig& config, int cpu, const std::set<int>& isolatedCpus);
// A chain runs at the highest priority of its stages.
int getFifoPriority(const PipelineConfig& config, const ProcessSpec& process);
int countInstances(const ChannelSpec& spec, const PipelineConfig& config);
// A channel some stage of this configuration reads (the dynamics-to-muscles
// ring exists only with [muscles]).
bool isChannelUsed(const ChannelSpec& spec, const PipelineConfig& config);
// "stats-<role>" or, for a per-worker stage, "stats-<role><instance>".
std::string getStatsChannelName(const StageSpec& spec, int instance);

std::unique_ptr<Stage> makeAcquisition(const StageContext&);
std::unique_ptr<Stage> makeIkWorker(const StageContext&);
std::unique_ptr<Stage> makeSequencer(const StageContext&);
std::unique_ptr<Stage> makeFilter(const StageContext&);
std::unique_ptr<Stage> makeDynamics(const StageContext&);
std::unique_ptr<Stage> makeMuscles(const StageContext&);
std::unique_ptr<Stage> makeJointReactions(const StageContext&);
std::unique_ptr<Stage> makeRecorder(const StageContext&);

}  // namespace rtmsk::pipeline
