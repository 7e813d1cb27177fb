// rtmsk run <pipeline.toml>, and the hidden `rtmsk __stage` entry point of
// the processes it starts.
#include <cstdio>
#include <string>

#include "cli.hpp"
#include "common/error.hpp"
#include "pipeline/config.hpp"
#include "pipeline/stage_runtime.hpp"
#include "pipeline/supervisor.hpp"

namespace rtmsk::cli {

int runPipelineCommand(const Flags& flags) {
    auto config = readConfig(flags.getOperand(0));
    if (flags.has("overwrite")) config.output.overwrite = true;
    return pipeline::runPipeline(config).exitCode;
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
