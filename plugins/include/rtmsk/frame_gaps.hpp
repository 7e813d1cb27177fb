#pragma once
// Device frames missed, from the frame numbers a device stamps (QTM's,
// NatNet's): a gap of a few frames is that many lost; a counter that runs
// backwards (a 32-bit wrap, a restarted capture) or leaps by more than any
// real dropout (over kLargestGap frames) is the counter restarting, counted
// once as a restart and never as billions of lost frames. Header-only, for
// the drivers; [rt] no allocation.
#include <cstdint>

namespace rtmsk::plugins {

class FrameGapCounter {
public:
    static constexpr std::uint64_t kLargestGap = 100000;  // frames: 100 s at 1 kHz

    void reset() { *this = FrameGapCounter{}; }
    // The stream restarted on purpose (a new StreamFrames): the next number starts afresh, the counts stay.
    void forgetLast() { has_ = false; }
    // The next delivered frame's number; `step`: numbers per delivered frame
    // (QTM's stream rate divisor), at least 1.
    void update(std::int64_t frameNumber, std::int64_t step = 1) {
        if (step < 1) step = 1;
        if (has_) {
            const std::int64_t delta = frameNumber - last_;
            if (delta <= 0 || delta / step > static_cast<std::int64_t>(kLargestGap)) ++restarts_;
            else if (delta > step) lost_ += static_cast<std::uint64_t>(delta / step - 1);
        }
        last_ = frameNumber;
        has_ = true;
    }
    std::uint64_t getLost() const { return lost_; }
    std::uint64_t getRestarts() const { return restarts_; }

private:
    bool has_ = false;
    std::int64_t last_ = 0;
    std::uint64_t lost_ = 0, restarts_ = 0;
};

}  // namespace rtmsk::plugins
