#pragma once
// Real-time playback for replay drivers: frame times mapped to the monotonic
// clock at a speed factor (0 = as fast as possible).
#include <time.h>

#include <cstdint>

namespace rtmsk::plugins {

class Pacer {
public:
    void setSpeed(double speed) { speed_ = speed; }
    void restart() { startNs_ = 0; }
    // Waits until the frame at deviceTime is due, at most timeoutNs; false if not yet due.
    bool waitFor(double deviceTime, std::int64_t timeoutNs) {
        if (speed_ <= 0) return true;
        const std::uint64_t now = nowNs();
        if (startNs_ == 0) {
            startNs_ = now;
            firstTime_ = deviceTime;
        }
        const auto due = startNs_ + static_cast<std::uint64_t>((deviceTime - firstTime_) / speed_ * 1e9);
        if (now >= due) return true;
        const std::uint64_t wait = due - now;
        if (static_cast<std::int64_t>(wait) > timeoutNs) {
            sleepNs(static_cast<std::uint64_t>(timeoutNs));
            return false;
        }
        sleepNs(wait);
        return true;
    }

private:
    double speed_ = 1.0, firstTime_ = 0;
    std::uint64_t startNs_ = 0;
    static std::uint64_t nowNs() {
        timespec ts;
        clock_gettime(CLOCK_MONOTONIC, &ts);
        return static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(ts.tv_nsec);
    }
    static void sleepNs(std::uint64_t ns) {
        timespec ts{static_cast<time_t>(ns / 1000000000ull), static_cast<long>(ns % 1000000000ull)};
        clock_nanosleep(CLOCK_MONOTONIC, 0, &ts, nullptr);
    }
};

}  // namespace rtmsk::plugins
