#pragma once
// A stage's counters, published through a latest-value slot
// (getStatsChannelName) for the supervisor and `rtmsk top`.
#include <cstdint>

#include "rtmsk/frame_layout.hpp"

namespace rtmsk::pipeline {

// Markers whose outliers are counted one by one (IK worker stats); a model
// with more has the rest counted only in StageStats::outliers.
inline constexpr int kMaxOutlierMarkers = 128;

// StageStats::markerRmsNm when none of the frames it covers had a pose.
inline constexpr std::uint64_t kNoMarkerRms = ~std::uint64_t{0};

struct alignas(64) StageStats {
    std::uint64_t framesIn, framesOut, dropped, lost, restarts;
    std::uint64_t heartbeatNs;  // non-zero once the stage is ready; refreshed while it runs
    std::uint64_t done;         // 1 once the stage saw the end of the stream
    // Who runs the stage now (a restarted worker overwrites it), so a new run
    // can refuse an instance whose old stages still live.
    std::uint64_t pid, pidStartTime;
    // Faults handled, each counted where it was handled:
    std::uint64_t deviceLost;  // acquisition: device frames the driver reports missed (frame-number gaps, broken packets)
    std::int64_t clockDriftPpb;  // acquisition: the device clock's fitted drift against this host (parts per billion)
    std::uint64_t clockResets;   // acquisition: device clock restarts or jumps the alignment started afresh from
    std::uint64_t badSamples;  // acquisition: driver samples refused (NULL arrays, NaN time)
    std::uint64_t badValues;   // acquisition: marker or plate values refused (NaN/Inf plates, Inf or absurd markers)
    std::uint64_t timeFaults;  // acquisition: time stamps not increasing; filter: re-initialised after a jump
    std::uint64_t clockDistrusted;  // filter: 1 once the device's time stamps went wrong kDistrustAfter times in a row (host times used)
    std::uint64_t outliers;    // IK: markers rejected by their residual
    std::uint64_t outliersByMarker[kMaxOutlierMarkers];  // IK: the same, per marker (in the pipeline's marker order)
    std::uint64_t resets;      // IK: frames that diverged and were solved again from the default pose
    std::uint64_t invalidPoses;  // IK: frames with too few markers to determine the model (kInvalidPose)
    std::uint64_t soFailures;    // dynamics: frames whose static optimisation did not converge (kStaticOptimizationFailed)
    std::uint64_t markerRmsNm;   // recorder: mean marker RMS error of the valid frames of the last 64, in nm (for rtmsk top); kNoMarkerRms: none valid
    std::uint64_t imuDropouts;   // acquisition: sensor-frames without an orientation (IK tracks the others that frame)
    std::uint64_t gapsFilled, gapsUnfilled;  // acquisition, [gaps]: marker-frames filled; missing ones of a cluster left missing
    std::uint64_t resumeSequence;  // sequencer: the next frame it forwards (where a replacement resumes)
    // Latency percentiles (ns) the recorder measured, per span (see kNumSpans).
    std::uint64_t p50[kNumSpans], p99[kNumSpans], p999[kNumSpans], max[kNumSpans];
    std::uint64_t firstAcquiredNs, lastDoneNs;  // recorder: the span of the run, for throughput
};

// The process a stage's statistics name still runs (same pid, same start time).
bool isStageProcessAlive(const StageStats& stats);

// "acquired_to_ik_start", ..., and "end_to_end": the latency spans' names.
const char* getSpanName(std::uint32_t span);

}  // namespace rtmsk::pipeline
