#pragma once
// `rtmsk run <pipeline.toml>`: creates the segments, starts every stage as its
// own pinned process, restarts crashed IK workers, stops cleanly on SIGINT or
// SIGTERM, removes its segments, and prints a summary.
#include <string>

#include "config.hpp"

namespace rtmsk::pipeline {

struct RunSummary {
    std::uint64_t acquired = 0, dropped = 0, recorded = 0, lostInQueue = 0, lostInSequencer = 0, lappedRecorder = 0, workerRestarts = 0;
    int exitCode = 0;
};

RunSummary runPipeline(const PipelineConfig& config, bool quiet = false);

}  // namespace rtmsk::pipeline
