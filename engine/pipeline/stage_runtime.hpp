#pragma once
// The runtime of a stage process: `rtmsk __stage <process> <instance> <index> <supervisor pid>`.
#include <sys/types.h>

#include <string>

namespace rtmsk::pipeline {

// Builds the process's stages (a chain: layout.processes) from the run plan
// the supervisor of `instance` published, and steps them until the stream
// ends or, after a stop (or the supervisor's death), until their input is
// drained. `index`: the instance of a per-worker stage, else -1.
int runStage(const std::string& process, const std::string& instance, int index, pid_t supervisor);

}  // namespace rtmsk::pipeline
