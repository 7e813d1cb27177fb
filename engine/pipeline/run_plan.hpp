#pragma once
// The run plan: everything a run fixes before any stage starts, made once
// by the supervisor (makeRunPlan) and read by every stage process
// (readRunPlan), so no stage parses the pipeline file again.
//   - the resolved configuration (config.hpp, config_resolution.hpp);
//   - the labels and frame sizes, from the model and the driver's shape
//     (asked of the driver once), in the info segment every reader reads;
//   - the one model path every stage loads: the configuration's model, or
//     the model calibrated from the first samples (imu.calibrate_frames).
// The configuration travels in the "plan" segment, encoded field by field
// by one function (describeConfig in run_plan.cpp) that both directions use.
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/config.hpp"
#include "rtmsk/frame_layout.hpp"
#include "rtmsk/pipeline_info.hpp"

namespace rtmsk::pipeline {

struct RunPlan {
    PipelineConfig config;  // resolved
    Labels labels;          // labels.modelFile: the model every stage loads
    FrameCounts counts;     // labels.markers are the marker tasks, in Field::Markers order
    double driverRateHz = 0;  // the driver's nominal rate (0: it does not say)
    const std::string& getModelFile() const { return labels.modelFile; }
};

// The supervisor's first phase: asks the driver for its shape, calibrates
// the IMUs if asked (imu_calibration.hpp), binds the markers and sensors to
// the model, and checks what depends on them (plates against loads.bodies,
// ik.min_markers against the marker tasks, the muscles' problem). Refuses,
// naming the key or file, before anything is created.
// With calibrate false (a check of the file), the IMUs are not calibrated
// and the configured model stands in for the calibrated one.
RunPlan makeRunPlan(const PipelineConfig& resolved, bool quiet, bool calibrate = true);

// The plan segment's value: the encoded configuration's size, then its bytes.
struct alignas(8) PlanBlob {
    std::uint64_t bytes;
};
// The configuration as bytes and back (the plan segment's value); decoding
// refuses a truncated or foreign value.
std::vector<std::uint8_t> encodeConfig(const PipelineConfig& config);
PipelineConfig decodeConfig(const std::uint8_t* bytes, std::size_t size);

// A stage process's view: the plan the supervisor of `instance` published.
RunPlan readRunPlan(const std::string& instance);

}  // namespace rtmsk::pipeline
