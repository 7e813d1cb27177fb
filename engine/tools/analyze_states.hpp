#pragma once
// The frames and states OpenSim's AnalyzeTool hands its analyses, from the
// setup's coordinates file or its states file:
//   coordinates: low-passed at the setup's cut-off with OpenSim's padding, a
//     quintic spline whose rates at the samples are the states' speeds, and
//     accelerations from a second quintic spline fitted through those rates
//     (not the coordinate spline's second derivative, which is the ID tool's);
//   states: each row's q (<coordinate>) and u (<coordinate>_u) as they are
//     (degrees when the file says so); no accelerations.
// The frames: the last sample at or before the analysis' start (begin()),
// every later row whose index is a multiple of step_interval (step()), and
// the last sample at or before its end (end()).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "multibody/model.hpp"
#include "parsers/setup/analyze_setup.hpp"

namespace rtmsk {

// q, q' and q'' of every model coordinate (model units), frames x coordinates;
// q'' is NaN from a states file (forward dynamics gives it there).
struct AnalyzeStates {
    Eigen::VectorXd time;
    Eigen::MatrixXd q, qd, qdd;
};
AnalyzeStates prepareAnalyzeStates(const Model& model, const AnalyzeToolSetup& setup, std::vector<std::string>* warnings = nullptr);

}  // namespace rtmsk
