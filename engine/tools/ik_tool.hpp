#pragma once
// Offline IK over a whole trial: pairs the model's markers with the TRC's,
// applies an OpenSim task set, solves frame by frame with warm starts, and
// turns the results into OpenSim's output tables.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "algorithm/gap_fill.hpp"
#include "algorithm/ik/ik.hpp"
#include "io/table_io.hpp"
#include "io/trc_io.hpp"
#include "parsers/setup/ik_setup.hpp"
#include "tools/c3d_input.hpp"
#include "tools/tool_support.hpp"
#include "trial/ik_tasks.hpp"

namespace rtmsk {

struct IkTrialOptions {
    IkSettings settings;
    std::optional<std::pair<double, double>> timeRange;
    std::vector<IkTaskSpec> tasks;    // empty: every marker in both model and TRC, weight 1
    const Table* coordinateFile = nullptr;  // for value_type from_file
    int minMarkers = -1;  // a frame with fewer is flagged invalid; -1: getDefaultMinMarkers
    bool markerLocations = true;  // fill IkTrialResult::markerLocations (one more kinematics pass per frame)
    // Marker gaps filled before each frame is solved, as the live pipeline's
    // acquisition fills them ([gaps]): the rigid-cluster fill over the task
    // markers in frame order, each filled marker's weight times filledWeight.
    std::optional<GapFillSettings> fillGaps;
    double filledWeight = 1;
};

// The trial's markers bound to the options' tasks (trial/ik_tasks.hpp).
inline IkTaskBinding bindIkTrial(const Model& model, const MarkerTrajectories& trc, const IkTrialOptions& options) {
    return bindIkTasks(model, trc.names, trc.sourceFile, options.tasks, options.coordinateFile != nullptr);
}

struct IkTrialResult {
    std::vector<std::string> markerNames;  // per marker task
    Eigen::VectorXd time;
    Eigen::MatrixXd q;                 // frames x coordinates (model units)
    Eigen::MatrixXd markerError;       // frames x marker tasks (m, NaN if missing)
    Eigen::MatrixXd markerLocations;   // frames x 3*marker tasks, ground (m); empty unless options.markerLocations
    Eigen::VectorXd rmsError, maxError, weightedSquaredError, totalSquaredError;
    Eigen::VectorXi iterations, markersUsed, markersRejected, markersFilled;
    std::vector<char> converged;
    int minMarkers = 0;  // a frame with fewer markers used is flagged invalid (valid = 0)
    double solveSeconds = 0;
    int getNumFrames() const { return static_cast<int>(time.size()); }
    int countUnconverged() const;
    int countInvalid() const;  // frames with fewer than minMarkers markers used
};

IkTrialResult runIkTrial(const Model& model, const MarkerTrajectories& trc, const IkTrialOptions& options,
                         const ProgressCallback& progress = {}, std::vector<std::string>* warnings = nullptr);

// OpenSim's output layouts.
Table makeCoordinatesTable(const Model& model, const Eigen::VectorXd& time, const Eigen::MatrixXd& q);
// The IK result as written: OpenSim's coordinates and, when some frame had
// too few markers, a last column kIkValidColumn (trial/ik_tasks.hpp).
Table makeIkMotionTable(const Model& model, const IkTrialResult& r);
// Coordinates that sit at a bound of their range in more than `fraction` of
// the valid frames: the model could not follow the markers there.
struct CoordinateAtBound {
    int coordinate = -1;
    bool upper = false;
    double bound = 0, fraction = 0;
};
std::vector<CoordinateAtBound> findCoordinatesAtBounds(const Model& model, const IkTrialResult& r, double fraction = 0.1);
// OpenSim's _ik_marker_errors.sto (getMarkerErrorLabels' columns).
Table makeMarkerErrorsTable(const IkTrialResult& r);
Table makeMarkerLocationsTable(const IkTrialResult& r);

// rtmsk ik: OpenSim's InverseKinematicsTool, from its setup (tools/tool_support.hpp's contract).
struct IkToolOptions {
    std::optional<C3dInputOptions> c3d;  // a C3D's markers instead of the setup's <marker_file>
    int minMarkers = -1;                          // IkTrialOptions::minMarkers
    std::optional<GapFillSettings> fillGaps;      // IkTrialOptions::fillGaps (rtmsk ik --fill-gaps)
    ProgressCallback progress;
};
struct IkToolRun {
    Model model;
    IkTrialResult result;
    std::vector<std::string> warnings;  // the model loader's, then the task binding's
    std::vector<std::string> inputs;    // the files read
};
IkToolRun runIkTool(const IkSetup& setup, const IkToolOptions& options = {});
// OpenSim's names: the setup's output motion, and as it asks
// <name>_ik_marker_errors.sto and <name>_ik_model_marker_locations.sto in
// its results directory (else beside the motion), <name> being the tool's
// name, else the motion's stem without a trailing "_ik". Returns the paths.
std::vector<std::string> writeIkOutputs(const IkToolRun& run, const IkSetup& setup);

// Rows of a TRC within an inclusive time range (1e-6 s slack for rounded stamps).
std::vector<int> selectFrames(const Eigen::VectorXd& time, const std::optional<std::pair<double, double>>& range,
                              const std::string& fileForMessages);

}  // namespace rtmsk
