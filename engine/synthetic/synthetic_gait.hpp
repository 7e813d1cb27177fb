#pragma once
// A gait-like synthetic trial made from a model: smooth periodic joint angles
// (right and left half a stride apart), forward progression, and the markers
// those angles put in space, plus optional Gaussian marker noise. Because the
// true q is known, it tests IK end to end without any external file.
#include <Eigen/Core>

#include "multibody/model.hpp"
#include "io/trc_io.hpp"

namespace rtmsk {

struct SyntheticGaitOptions {
    double duration = 10.0;    // s
    double rate = 100.0;       // frames/s
    double strideHz = 0.9;     // strides per second
    double speed = 1.2;        // m/s along x
    double noiseStdDev = 1e-3; // m, per marker axis
    unsigned seed = 1;
};

struct SyntheticTrial {
    MarkerTrajectories markers;  // every model marker
    Eigen::MatrixXd qTrue;       // frames x coordinates
};

SyntheticTrial makeSyntheticGait(const Model& model, const SyntheticGaitOptions& options);

// The true pose at time t (for sources that generate frames one at a time).
void calcSyntheticGaitPose(const Model& model, const SyntheticGaitOptions& options, double t, Eigen::VectorXd& q);

}  // namespace rtmsk
