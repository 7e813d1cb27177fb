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

int runPipelineCommand(int argc, char** argv) {
    if (argc < 1) throw Error("usage: rtmsk run <pipeline.toml>");
    const auto config = readConfig(argv[0]);
    return pipeline::runPipeline(config).exitCode;
}

int runStageCommand(int argc, char** argv) {
    if (argc < 3) throw Error("usage: rtmsk __stage <process> <instance> <index> [<supervisor pid>] (started by rtmsk run)");
    try {
        return pipeline::runStage(argv[0], argv[1], std::stoi(argv[2]), argc > 3 ? std::stoi(argv[3]) : 0);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "rtmsk %s: error: %s\n", argv[0], e.what());
        return 1;
    }
}

}  // namespace rtmsk::cli
