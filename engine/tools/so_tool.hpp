#pragma once
// Offline static optimisation, run from OpenSim's AnalyzeTool setup as its
// StaticOptimization analysis runs: the coordinates prepared as the tool
// prepares them (6 Hz low-pass with OpenSim's padding, quintic splines; the
// same chain as rtmsk id), q'' from the splines, the external loads of its
// ExternalLoads file, the model's muscles plus the force set files'
// coordinate actuators, one frame per sample from the last at or before
// start_time to the last at or before end_time.
#include <string>
#include <vector>

#include "algorithm/static_optimization.hpp"
#include "io/table_io.hpp"
#include "parsers/setup/so_setup.hpp"

namespace rtmsk {

struct StaticOptimizationRun {
    std::vector<std::string> actuators;
    Eigen::VectorXd time;
    Eigen::MatrixXd activation, force;  // frames x actuators
    std::vector<StaticOptimizationStatus> status;
    double solveSeconds = 0;  // muscle paths and the optimisation, not ID or file work
    int countUnconverged() const;
};

std::vector<ReserveActuator> bindReserves(const Model& model, const std::vector<ActuatorSpec>& specs);

// The model's muscles, with the reserves of the model's own ForceSet and of
// `actuatorFiles`, as OpenSim's StaticOptimization assembles them (offline
// and in the pipeline alike). Throws naming what cannot be modelled, or an
// empty problem.
StaticOptimizationProblem makeStaticOptimizationProblem(const Model& model, const std::vector<std::string>& actuatorFiles,
                                                        const StaticOptimizationSettings& settings);

StaticOptimizationRun runStaticOptimizationTool(const Model& model, const StaticOptimizationSetup& setup,
                                                std::vector<std::string>* warnings = nullptr);

// OpenSim's <name>_StaticOptimization_activation.sto and _force.sto.
Table makeStaticOptimizationTable(const StaticOptimizationRun& run, bool forces);

}  // namespace rtmsk
