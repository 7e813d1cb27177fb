#pragma once
// What parsing leaves open, resolved once, after it: the driver's path, the
// plates' bodies a replay's ExternalLoads names, the layout (a name, the
// default, or chains, checked against the stage table), and what [cpus]
// pins. Parsing knows nothing of the stages or the install; this is where
// the configuration meets them, and the only place.
#include <string>

#include "pipeline/config.hpp"

namespace rtmsk::pipeline {

// A driver plugin by path, or by name in this install's plugin folder:
// "qualisys" or "rtmsk_driver_qualisys.so" -> <pluginDir>/rtmsk_driver_qualisys.so.
std::string findDriverPlugin(const std::string& name, const std::string& pluginDir);

// Resolves `c` in place (c.resolved then true; a second call changes
// nothing). pluginDir: where bare plugin names are looked for ("" refuses
// them). Throws Error naming the file, the key and the reason.
void resolvePipelineConfig(PipelineConfig& c, const std::string& pluginDir);

}  // namespace rtmsk::pipeline
