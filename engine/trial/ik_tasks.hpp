#pragma once
// A trial's markers bound to a model's IK tasks, and the per-frame fit
// report, shared by offline IK (tools/ik_tool.hpp), scaling's marker
// placement and the live IK workers, so every one of them pairs markers
// with tasks and reports a frame the same way.
#include <string>
#include <vector>

#include "algorithm/ik/ik.hpp"
#include "parsers/setup/ik_setup.hpp"

namespace rtmsk {

// Which of the source's markers feeds each marker task, plus the coordinate tasks.
struct IkTaskBinding {
    std::vector<MarkerTask> markerTasks;
    std::vector<int> sourceMarker;  // per marker task: the marker's index among the source's markers
    std::vector<CoordinateTask> coordinateTasks;
    std::vector<IkTaskSpec> coordinateTaskSpecs;
    std::vector<std::string> warnings;
};

// OpenSim's rules: a task set's applied marker tasks whose marker is in both
// the model and the source (the others named in `warnings`); without any
// marker task, every marker in both, weight 1. `markerSource` names the
// source in messages (a file, a driver). Throws when no marker task is left,
// or a coordinate task names no coordinate or wants a file it does not have.
IkTaskBinding bindIkTasks(const Model& model, const std::vector<std::string>& sourceMarkers, const std::string& markerSource,
                          const std::vector<IkTaskSpec>& tasks, bool haveCoordinateFile = false);

// Fewer markers than this leave the model undetermined: half the marker tasks, at least 3.
int getDefaultMinMarkers(int markerTasks);
// The column rtmsk ik adds to its motion when some frame had too few markers:
// 1 a valid pose, 0 the solver's guess. OpenSim's tools ignore it; rtmsk id
// says which of the frames it solves were guesses.
inline constexpr const char* kIkValidColumn = "rtmsk_ik_valid";

// OpenSim's _ik_marker_errors.sto columns (total_squared_error,
// marker_error_RMS, marker_error_max), then per-frame flags: converged,
// markers_used, markers_rejected (outliers) and valid (enough markers to
// determine the model), markers_filled (placed by gap filling rather than seen).
std::vector<std::string> getMarkerErrorLabels();
inline constexpr int kMarkerErrorValues = 8;
// [rt] One row in that order. No marker, no error: 0 (never NaN, which would
// make the table unreadable), the frame flagged valid = 0.
void fillMarkerErrorRow(double totalSquaredError, double rmsError, double maxError, bool converged, int markersUsed, int markersRejected,
                        bool valid, int markersFilled, double out[kMarkerErrorValues]);

}  // namespace rtmsk
