#pragma once
// Maps a device's time stamps to this host's CLOCK_MONOTONIC.
//
// A camera system stamps each frame with its own clock; the host sees the
// frame arrive later, by a delay that has a floor (exposure, processing,
// network) and a jitter above it (queues, scheduling, bursts), and the two
// clocks run at slightly different rates (crystals differ by tens of ppm).
// Arrival = offset + rate × device time + floor + jitter, jitter ≥ 0.
//
// The estimator is a windowed minimum-delay fit, the classic one-way clock
// skew estimate: the samples that arrived with the least delay lie on the
// line we want, the others lie above it.
//   - Device time is cut into blocks (0.25 s); each block keeps its sample
//     with the least delay under the current line.
//   - Over the last 32 blocks (8 s), a least-squares line through those
//     minima gives the rate (drift); the line is then lowered onto the lowest
//     of them, so it is a floor no block minimum lies under.
//   - Until two blocks are in, the rate is taken as 1 and the offset is the
//     least delay seen so far.
//   - A device clock that goes backwards, or jumps by more than a second
//     against the line (QTM restarted, a replay looping), starts it afresh:
//     counted in getResets().
// calcHostNs(t) is then when a frame stamped t would have arrived with the
// least delay: the frame's scheduled arrival. Its distance to the real
// arrival is the jitter the host added. The floor itself cannot be seen
// from one-way stamps; a device that reports its own latency (NatNet) can
// add it.
//
// Fixed storage, no allocation: every call may run on the real-time path.
#include <array>
#include <cstdint>

namespace rtmsk::plugins {

class ClockAlignment {
public:
    static constexpr double kBlockSeconds = 0.25;
    static constexpr int kWindowBlocks = 32;
    static constexpr double kJumpSeconds = 1.0;

    // [rt] One sample: its device time stamp (s) and when it arrived here (CLOCK_MONOTONIC ns).
    void update(double deviceTimeS, std::uint64_t arrivalNs);
    // [rt] The host time (CLOCK_MONOTONIC ns) of device time t; 0 before the first update().
    std::uint64_t calcHostNs(double deviceTimeS) const;
    // Device clock rate against the host's, in parts per million: +10 = the host counts 10 µs more per device second.
    double getDriftPpm() const { return (slopeNsPerS_ / 1e9 - 1) * 1e6; }
    // True once the rate is fitted (two blocks in), not assumed.
    bool isLocked() const { return count_ >= 2; }
    std::uint64_t getResets() const { return resets_; }

private:
    struct Point {
        double x, y;  // device seconds and host ns, both since the origin
    };
    void restart(double deviceTimeS, std::uint64_t arrivalNs);
    void fit();
    double calcResidual(const Point& p) const { return p.y - (interceptNs_ + slopeNsPerS_ * p.x); }

    bool started_ = false;
    double originS_ = 0;
    std::uint64_t originNs_ = 0;
    double lastX_ = 0;
    double slopeNsPerS_ = 1e9, interceptNs_ = 0;
    double blockStartX_ = 0;
    Point blockBest_{};
    std::array<Point, kWindowBlocks> minima_{};
    int next_ = 0, count_ = 0;
    std::uint64_t resets_ = 0;
};

}  // namespace rtmsk::plugins
