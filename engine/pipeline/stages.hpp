#pragma once
// The pipeline's processes. Each runs as `rtmsk __stage <role> <config> [index]`,
// started and watched by the supervisor (`rtmsk run`).
#include <string>

#include "config.hpp"

namespace rtmsk::pipeline {

// Channel names, shared by the supervisor (which creates them) and the stages.
std::string ikChannel(int worker);
std::string statsChannel(const std::string& role, int index = -1);

int runStage(const std::string& role, const PipelineConfig& config, int index);

}  // namespace rtmsk::pipeline
