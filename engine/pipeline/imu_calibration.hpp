#pragma once
// Live IMU calibration (imu.calibrate_frames), the run plan's first step
// when asked for.
#include <string>

#include "multibody/model.hpp"
#include "pipeline/config.hpp"

namespace rtmsk::pipeline {

// The static phase (imu.calibrate_frames): the driver's first samples, each
// sensor's orientations averaged (eigenvector mean) and placed on the model
// as OpenSense's IMUPlacer does; the calibrated model is written to the
// output folder and becomes the model of every stage. Reports the spread.
// Returns the calibrated model's path.
std::string calibrateImus(const PipelineConfig& c, const Model& model, bool quiet);

}  // namespace rtmsk::pipeline
