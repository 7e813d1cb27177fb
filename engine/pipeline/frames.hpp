#pragma once
// The frames the pipeline's processes exchange through shm/, and each stage's
// counters. All fixed-size and trivially copyable; times are CLOCK_MONOTONIC ns.
#include <cstdint>

namespace rtmsk::pipeline {

constexpr int kMaxMarkers = 96;
constexpr int kMaxCoordinates = 48;
constexpr int kMaxPlates = 4;
constexpr int kMaxJoints = 48;
constexpr int kMaxIkWorkers = 16;

// Per-frame time stamps, one per stage, so latency is measured, not guessed.
struct StageTimes {
    std::uint64_t acquired = 0, ikStart = 0, ikEnd = 0, sequenced = 0, filtered = 0, idDone = 0;
};

enum FrameFlags : std::uint32_t { kEndOfStream = 1u };

struct alignas(64) MarkerFrame {
    std::uint64_t sequence;
    std::uint32_t flags, pad;
    double time;  // device time, s
    StageTimes t;
    double markers[3 * kMaxMarkers];  // in the model's marker-task order, m; NaN = missing
    double plates[9 * kMaxPlates];    // force, point, free torque per plate, ground
};

struct alignas(64) IkFrame {
    std::uint64_t sequence;
    std::uint32_t flags;
    std::int32_t worker;
    double time;
    StageTimes t;
    double rmsError, maxError;
    std::uint32_t converged, iterations;
    double q[kMaxCoordinates];
    double plates[9 * kMaxPlates];
};

struct alignas(64) OutputFrame {
    std::uint64_t sequence;
    std::uint32_t flags, converged;
    double time;
    StageTimes t;
    double qIk[kMaxCoordinates];  // the IK solution, before filtering
    double q[kMaxCoordinates], qd[kMaxCoordinates], qdd[kMaxCoordinates], tau[kMaxCoordinates];
    double plates[9 * kMaxPlates];  // filtered: force and moment about the ground origin, per plate
    // Per joint (model file order): the moment the parent applies to the
    // child about the joint centre, in the child body's frame (N m) -- the
    // knee's x is the frontal-plane (adduction) moment in OpenSim's leg
    // models -- and the joint centre in ground (m), for stick figures.
    double jointMoment[3 * kMaxJoints];
    double jointCenter[3 * kMaxJoints];
};

// What a reader needs to interpret OutputFrame, published once by the
// supervisor before any stage starts ("info" segment). `startedNs` changes
// when a pipeline restarts under the same instance name.
struct alignas(64) PipelineInfo {
    static constexpr std::uint32_t kLayoutVersion = 1;
    std::uint32_t layoutVersion, numCoordinates, numJoints, numPlates;
    std::uint64_t startedNs;
    char modelName[64];
    char modelFile[256];
    char coordinateNames[kMaxCoordinates][48];
    char coordinateUnits[kMaxCoordinates][8];    // "rad" or "m"
    char forceNames[kMaxCoordinates][56];        // OpenSim's ID labels: <coordinate>_moment or _force
    char forceUnits[kMaxCoordinates][8];         // "N m" or "N"
    char jointNames[kMaxJoints][48];
    std::int32_t jointParent[kMaxJoints];        // the joint that moves this joint's parent body; -1 = ground
};

// The marker names the driver delivers, published by acquisition for the IK workers.
struct alignas(64) MarkerSet {
    std::uint32_t count, pad;
    char names[kMaxMarkers][48];
};

// A stage's counters, published through a latest-value slot.
struct alignas(64) StageStats {
    std::uint64_t framesIn, framesOut, dropped, lost, restarts;
    std::uint64_t heartbeatNs;
    std::uint64_t done;  // 1 once the stage saw the end of the stream
    // Latency percentiles (ns) the recorder measured, per stage and end to end.
    std::uint64_t p50[6], p99[6], p999[6], max[6];
    std::uint64_t firstAcquiredNs, lastDoneNs;  // recorder: the span of the run, for throughput
};

}  // namespace rtmsk::pipeline
