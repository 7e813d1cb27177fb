#pragma once
// The pipeline's stages as data, in path order. The supervisor's children,
// their start order, pinning keys, statistics and clean-up, the config's
// `cpus.*` keys and the latency spans all derive from this table: adding a
// stage is one entry here and one file in stages/.
#include <sys/types.h>

#include <memory>
#include <string>
#include <vector>

#include "pipeline/stage.hpp"

namespace rtmsk::pipeline {

struct StageSpec {
    const char* role;         // `rtmsk __stage <role>`, stats "stats-<role>", config key cpus.<role>
    const char* input;        // channel it consumes (channels.hpp), nullptr for the source
    const char* output;       // channel it produces, nullptr for the sink
    Stamp startStamp;         // stamped when it starts on a frame (Stamp::Count: none)
    Stamp doneStamp;          // stamped when it hands a frame on (Stamp::Count: none)
    bool perWorker;           // one instance per IK worker (ik.workers)
    bool restartOnCrash;      // the supervisor restarts it after a crash (IK: its frame is counted lost;
                              // filter, dynamics: the replacement continues after their last output)
    std::unique_ptr<Stage> (*make)(const StageContext&);
};

const std::vector<StageSpec>& getStageRegistry();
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
int countInstances(const ChannelSpec& spec, const PipelineConfig& config);
// "stats-<role>" or, for a per-worker stage, "stats-<role><instance>".
std::string getStatsChannelName(const StageSpec& spec, int instance);

std::unique_ptr<Stage> makeAcquisition(const StageContext&);
std::unique_ptr<Stage> makeIkWorker(const StageContext&);
std::unique_ptr<Stage> makeSequencer(const StageContext&);
std::unique_ptr<Stage> makeFilter(const StageContext&);
std::unique_ptr<Stage> makeDynamics(const StageContext&);
std::unique_ptr<Stage> makeRecorder(const StageContext&);

// The body of `rtmsk __stage <role> <config> <index> <supervisor pid>`:
// builds the stage and steps it until the stream ends or, after a stop (or
// the supervisor's death), until its input is drained.
int runStage(const std::string& role, const PipelineConfig& config, int index, pid_t supervisor);

// Every segment name of one run (channels, statistics, info), and their removal.
std::vector<std::string> listRunSegments(const PipelineConfig& config);
void unlinkRunSegments(const PipelineConfig& config);
// The process a stage's statistics name still runs (same pid, same start time).
bool isStageProcessAlive(const StageStats& stats);

}  // namespace rtmsk::pipeline
