#pragma once
// A stage's counters, published through a latest-value slot
// (getStatsChannelName) for the supervisor and `rtmsk top`.
#include <cstdint>

#include "rtmsk/frame_layout.hpp"

namespace rtmsk::pipeline {

struct alignas(64) StageStats {
    std::uint64_t framesIn, framesOut, dropped, lost, restarts;
    std::uint64_t heartbeatNs;  // non-zero once the stage is ready
    std::uint64_t done;         // 1 once the stage saw the end of the stream
    // Latency percentiles (ns) the recorder measured, per span (see kNumSpans).
    std::uint64_t p50[kNumSpans], p99[kNumSpans], p999[kNumSpans], max[kNumSpans];
    std::uint64_t firstAcquiredNs, lastDoneNs;  // recorder: the span of the run, for throughput
};

// "acquired_to_ik_start", ..., and "end_to_end": the latency spans' names.
const char* getSpanName(std::uint32_t span);

}  // namespace rtmsk::pipeline
