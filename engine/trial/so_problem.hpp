#pragma once
// Static optimisation's problem as OpenSim's StaticOptimization assembles
// it, offline (rtmsk so) and in the pipeline's muscles stage alike.
#include <string>
#include <vector>

#include "algorithm/static_optimization.hpp"
#include "multibody/actuator.hpp"

namespace rtmsk {

// Each actuator bound to the model (bindActuator); throws naming the first that does not fit.
std::vector<Actuator> bindActuators(const Model& model, std::vector<Actuator> actuators);

// The actuators of the model's own ForceSet (not its muscles) and of
// `actuatorFiles`, bound, as OpenSim's tools append a force set file: an
// actuator whose name the model already has is skipped, as OpenSim's
// ForceSet::append skips it (reported in `warnings`).
std::vector<Actuator> collectActuators(const Model& model, const std::vector<std::string>& actuatorFiles, std::vector<std::string>* warnings);

// The model's muscles, with the reserves of the model's own ForceSet and of
// `actuatorFiles`, as OpenSim's StaticOptimization assembles them (offline
// and in the pipeline alike): a file's actuator whose name the model already
// has is skipped, as OpenSim's ForceSet::append skips it (reported in
// `warnings`). Throws naming what cannot be modelled, or an empty problem.
StaticOptimizationProblem makeStaticOptimizationProblem(const Model& model, const std::vector<std::string>& actuatorFiles,
                                                        const StaticOptimizationSettings& settings,
                                                        std::vector<std::string>* warnings = nullptr);

}  // namespace rtmsk
