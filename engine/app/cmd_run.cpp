// rtmsk run <pipeline.toml>, and the hidden `rtmsk __stage` entry point of
// the processes it starts.
#include <cstdio>
#include <string>

#include "cli.hpp"
#include "common/error.hpp"
#include "pipeline/config.hpp"
#include "pipeline/run_plan.hpp"
#include "pipeline/stage_runtime.hpp"
#include "pipeline/supervisor.hpp"

namespace rtmsk::cli {

int runPipelineCommand(const Flags& flags) {
    auto config = readConfig(flags.getOperand(0));
    if (flags.has("overwrite")) config.output.overwrite = true;
    if (flags.has("check")) {
        const pipeline::RunPlan plan = pipeline::makeRunPlan(config, false, false);  // the IMU calibration, if any, is the run's
        std::printf("%s: ready: model %s (%zu coordinates), driver %s (%zu marker tasks, %zu orientation tasks, %d plates), layout %s, "
                    "%d IK worker(s)%s; recording into %s\n",
                    config.file.c_str(), plan.getModelFile().c_str(), plan.labels.coordinates.size(), config.driver.plugin.c_str(),
                    plan.labels.markers.size(), plan.labels.orientations.size(), plan.labels.getNumPlates(), config.layout.name.c_str(),
                    config.ik.workers, config.muscles.enabled ? ", static optimisation on" : "", config.output.directory.c_str());
        return 0;
    }
    pipeline::RunOptions options;
    if (flags.has("seconds")) options.seconds = getNumber(flags, "seconds", 1e-3, 1e7);
    return pipeline::runPipeline(config, options).exitCode;
}

int runStageCommand(const Flags& flags) {
    const std::string& process = flags.operands[0];
    try {
        return pipeline::runStage(process, flags.operands[1], std::stoi(flags.operands[2]), std::stoi(flags.getOperand(3, "0")));
    } catch (const std::exception& e) {
        std::fprintf(stderr, "rtmsk %s: error: %s\n", process.c_str(), e.what());
        return 1;
    }
}

}  // namespace rtmsk::cli
