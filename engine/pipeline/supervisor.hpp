#pragma once
// `rtmsk run <pipeline.toml>`, in phases:
//   1. config resolution (config_resolution.hpp), if the caller did not;
//   2. the run plan (run_plan.hpp): the driver's shape, IMU calibration, the
//      labels and sizes, the one model path;
//   3. the segments (segments.hpp), created before any stage;
//   4. the Supervisor (supervisor.cpp): starts every stage as its own pinned
//      process, watches them (restarts, stalls, a stopped baton holder),
//      stops cleanly on SIGINT or SIGTERM;
//   5. the summary (run_summary.hpp); the segments removed.
#include "pipeline/config.hpp"
#include "pipeline/run_summary.hpp"

namespace rtmsk::pipeline {

struct RunOptions {
    bool quiet = false;  // no summary printed (the caller reports)
    // Stop (as Ctrl-C does: every stage drains, the recording completes)
    // this long after the stages started; 0: when the source ends. A looped
    // replay or a live device never ends by itself.
    double seconds = 0;
};

// Resolves `config` if needed (bare plugin names are then refused: resolve
// with the install's plugin folder first, as `rtmsk run` does).
RunSummary runPipeline(const PipelineConfig& config, const RunOptions& options = {});

}  // namespace rtmsk::pipeline
