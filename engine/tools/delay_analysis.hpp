#pragma once
// Choosing the real-time filter's cut-off, measured: the RTOSIM paper's
// second analysis (Pizzolato et al. 2017) on a lab's own trial.
//
// The offline reference is OpenSim's ID chain (rtmsk's ID tool: zero-phase
// low-pass at the reference cut-off, 6 Hz by default). The real-time path is
// the pipeline's: the causal filter at cut-off fc on the IK poses and on the
// ground loads (force and moment about the ground origin), then inverse
// dynamics frame by frame. For each fc:
//   - the delay: the lag that maximises the cross-correlation of real-time
//     against offline joint moments (mean over the joints' rotational
//     coordinates, the root's six excluded), refined between samples by a
//     parabola through the peak;
//   - RMSE and time-aligned RMSE (the real-time moments shifted back by the
//     delay) per coordinate and gait cycle, averaged.
// Gait cycles run from one contact onset of a ground load (vertical force
// rising through contactN) to its next; a load touched once gives its
// contact itself. The minima of the two curves bound the choice: the
// aligned RMSE's the lower bound (shape kept best), the RMSE's the upper
// (delay and shape together). The causal filter is a 2nd-order Butterworth
// whose low-frequency group delay is sqrt(2) / (2 pi fc), reported beside.
#include <string>
#include <vector>

#include "multibody/model.hpp"
#include "trial/external_loads.hpp"
#include "tools/c3d_input.hpp"
#include "tools/ik_tool.hpp"

namespace rtmsk {

struct DelayAnalysisOptions {
    double referenceCutoffHz = 6;
    double firstHz = 1, lastHz = 80, stepHz = 1;  // cut-offs above a quarter of the frame rate are skipped
    double contactN = 20;
    double startupSeconds = 0.5;  // cycles starting earlier are left out (the filters settle)
};

struct DelayPoint {
    double cutoffHz = 0, delaySeconds = 0, rmse = 0, alignedRmse = 0, analyticDelaySeconds = 0;
    // Per compared coordinate (DelayAnalysis::coordinates), averaged over the cycles.
    std::vector<double> rmsePerCoordinate, alignedRmsePerCoordinate;
};

struct DelayAnalysis {
    std::vector<DelayPoint> points;
    std::vector<std::string> coordinates;  // the moments compared
    int cycles = 0;
    double frameRateHz = 0;
    const DelayPoint* findLowerBound() const;  // least time-aligned RMSE
    const DelayPoint* findUpperBound() const;  // least RMSE
};

DelayAnalysis analyzeFilterDelay(const Model& model, const IkTrialResult& ik, const ExternalLoads& loads, const DelayAnalysisOptions& options);

// delay_analysis.csv, delay_analysis_per_dof.csv (each coordinate at each
// cut-off), .svg (both RMSE curves and the delay against the cut-off) and
// .txt (the summary, with the per-DOF table at both bounds) in dir.
void writeDelayAnalysis(const DelayAnalysis& a, const std::string& dir, const std::string& trialName);
std::string makeDelaySummary(const DelayAnalysis& a, const std::string& trialName);

// rtmsk analyze delay (tools/tool_support.hpp's contract): IK of the setup's
// trial once, then the analysis against its ground loads.
struct DelayToolOptions {
    std::optional<C3dInputOptions> c3d;  // markers and plates from a C3D, instead of the setup's TRC and externalLoadsFile
    std::string externalLoadsFile;
    DelayAnalysisOptions analysis;
    ProgressCallback progress;  // of the IK
};
struct DelayToolRun {
    Model model;
    IkTrialResult ik;
    DelayAnalysis analysis;
    std::string trialName;  // the markers' file stem
    std::vector<std::string> notes, warnings, inputs;
};
DelayToolRun runDelayTool(const IkSetup& setup, const DelayToolOptions& options);
// writeDelayAnalysis's files in dir ("": <trial>_delay); returns the paths.
std::vector<std::string> writeDelayOutputs(const DelayToolRun& run, const std::string& dir);

}  // namespace rtmsk
