#pragma once
// Offline static optimisation, run from OpenSim's AnalyzeTool setup as its
// StaticOptimization analysis runs: the coordinates prepared as the
// AnalyzeTool prepares them (low-pass with OpenSim's padding, a quintic
// spline whose rates at the samples are the states' speeds, accelerations
// from a second quintic spline through those speeds), the external loads of
// its ExternalLoads file, the model's muscles, passive forces and actuators
// plus the force set files' actuators, and OpenSim's frames (the first
// sample at or before start_time, every step_interval-th row of the states
// storage, the last sample at or before end_time).
#include <string>
#include <vector>

#include "algorithm/static_optimization.hpp"
#include "io/table_io.hpp"
#include "parsers/setup/analyze_setup.hpp"
#include "tools/tool_support.hpp"
#include "trial/so_problem.hpp"

namespace rtmsk {

struct StaticOptimizationRun {
    std::vector<std::string> actuators;
    Eigen::VectorXd time;
    Eigen::MatrixXd activation, force;  // frames x actuators
    // The model's passive forces, as OpenSim's force file records them after
    // the actuators: per CoordinateLimitForce its force and PotentialEnergy.
    std::vector<std::string> passiveLabels;
    Eigen::MatrixXd passive;  // frames x passiveLabels
    // The external loads as OpenSim's force file records them, per
    // ExternalForce: <body>_<name>_{Fx,Fy,Fz} (in ground), _{px,py,pz} (in
    // the body it acts on), _{Tx,Ty,Tz} (in ground).
    std::vector<std::string> externalLabels;
    Eigen::MatrixXd external;  // frames x externalLabels
    // The force file's columns in OpenSim's order: the model's ForceSet as
    // listed (muscles, passive forces, its own actuators), then the force set
    // files' actuators, then the external loads. Each an index into
    // actuators, then passiveLabels, then externalLabels.
    std::vector<int> forceColumns;
    std::vector<StaticOptimizationStatus> status;
    double solveSeconds = 0;  // muscle paths and the optimisation, not ID or file work
    int countUnconverged() const;
};

StaticOptimizationRun runStaticOptimizationTool(const Model& model, const StaticOptimizationSetup& setup,
                                                std::vector<std::string>* warnings = nullptr);

// OpenSim's <name>_StaticOptimization_activation.sto and _force.sto.
Table makeStaticOptimizationTable(const StaticOptimizationRun& run, bool forces);

// rtmsk so: an AnalyzeTool setup's StaticOptimization (tools/tool_support.hpp's contract).
struct SoToolRun {
    Model model;
    StaticOptimizationRun result;
    std::vector<std::string> warnings;  // the loader's and the tool's
    std::vector<std::string> inputs;
};
SoToolRun runSoTool(const StaticOptimizationSetup& setup);
// <name>_StaticOptimization_activation.sto and _force.sto in the results directory.
std::vector<std::string> writeSoOutputs(const SoToolRun& run, const StaticOptimizationSetup& setup);

}  // namespace rtmsk
