#pragma once
// `rtmsk run <pipeline.toml>`: creates the segments, starts every stage as its
// own pinned process, restarts crashed IK workers, stops cleanly on SIGINT or
// SIGTERM, removes its segments, and prints a summary.
#include <string>

#include "config.hpp"

namespace rtmsk::pipeline {

// Every sample the driver delivered is in exactly one of: refused (bad
// driver output), dropped at acquisition, lost (declared by the sequencer;
// takenFromWorkers says how many of those a dead or frozen worker held),
// recorded, lapped by the recorder, or in flight when a stage failed.
struct RunSummary {
    std::uint64_t acquired = 0, refused = 0, dropped = 0, lost = 0, takenFromWorkers = 0, recorded = 0, lappedRecorder = 0, inFlight = 0;
    std::uint64_t deviceLost = 0;  // frames the device sent that never became samples (not part of `acquired`)
    double deviceClockDriftPpm = 0;  // live drivers: the device clock against this host's
    std::uint64_t deviceClockResets = 0;
    std::uint64_t invalidPoses = 0;  // frames with too few markers: recorded, flagged, no pose
    std::uint64_t soFailures = 0;    // frames whose static optimisation did not converge: recorded, flagged
    std::uint64_t restarts = 0;  // stages restarted after a crash (IK workers, filter, dynamics)
    double framesPerSecond = 0;  // recorded frames per second of host time, first frame acquired to last frame done
    int exitCode = 0;  // 1 when a stage failed or a stop had to kill one
};

RunSummary runPipeline(const PipelineConfig& config, bool quiet = false);

}  // namespace rtmsk::pipeline
