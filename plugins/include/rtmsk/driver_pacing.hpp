#pragma once
// Real-time playback for replay drivers: frame times mapped to the monotonic
// clock at a speed factor (0 = as fast as possible), and the options every
// replay driver shares (speed, loop, max_frames).
#include <time.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "rtmsk/driver_sdk.hpp"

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

// Which file frame comes next, with looping and a frame limit. A looped
// replay keeps counting: frame numbers and device times grow across laps.
class ReplaySchedule {
public:
    enum : int { kEnd = -1, kNotDue = -2 };

    // Takes speed, loop and max_frames; false for any other key.
    bool configure(const std::string& key, const std::string& value) {
        if (key == "speed") {
            const double speed = parseNumberOption(key, value, 0, 1e6);  // 0 = as fast as possible
            // Slower than a thousandth the pacer's arithmetic overflows, and nothing is watchable: said, not played as fast as it goes.
            if (speed > 0 && speed < 1e-3)
                throw std::invalid_argument("option 'speed' = " + value + ": give 0 (as fast as possible) or 0.001 to 1e6 times the real rate");
            pacer_.setSpeed(speed);
        } else if (key == "loop") {
            loop_ = parseFlagOption(key, value);
        } else if (key == "max_frames") {
            maxFrames_ = parseIntegerOption(key, value, 0, 1LL << 50);
        } else {
            return false;
        }
        return true;
    }

    // numFrames frames starting at firstTime, one lap lasting lapSeconds.
    void restart(int numFrames, double lapSeconds) {
        numFrames_ = numFrames;
        lapSeconds_ = lapSeconds;
        next_ = 0;
        laps_ = 0;
        delivered_ = 0;
        pacer_.restart();
    }

    // The file frame to deliver now, kNotDue when the timeout passed first,
    // or kEnd. `fileTime` is that frame's time within its lap.
    template <class FileTime>
    int next(FileTime fileTime, std::int64_t timeoutNs) {
        if (maxFrames_ > 0 && delivered_ >= maxFrames_) return kEnd;
        if (next_ >= numFrames_) {
            if (!loop_ || numFrames_ == 0) return kEnd;
            next_ = 0;
            ++laps_;
        }
        deviceTime_ = fileTime(next_) + laps_ * lapSeconds_;
        if (!pacer_.waitFor(deviceTime_, timeoutNs)) return kNotDue;
        frameNumber_ = static_cast<std::uint64_t>(laps_) * static_cast<std::uint64_t>(numFrames_) + static_cast<std::uint64_t>(next_);
        ++delivered_;
        return next_++;
    }

    std::uint64_t getFrameNumber() const { return frameNumber_; }
    double getDeviceTime() const { return deviceTime_; }

    // What read() returns when next() gave no frame (kEnd or kNotDue).
    static int toReadResult(int next) { return next == kEnd ? RTMSK_READ_END : RTMSK_READ_TIMEOUT; }
    // The sample of the frame next() just gave: its number and device time,
    // and the driver's filled buffers (an empty one is no array: nullptr).
    void fillSample(rtmsk_driver_sample& s, const std::vector<double>& markers, const std::vector<double>& plates,
                    const std::vector<double>& orientations = {}) const {
        const auto arrayOf = [](const std::vector<double>& v) { return v.empty() ? nullptr : v.data(); };
        s.frame_number = frameNumber_;
        s.device_time_s = deviceTime_;
        s.markers = arrayOf(markers);
        s.plates = arrayOf(plates);
        s.orientations = arrayOf(orientations);
    }

private:
    Pacer pacer_;
    bool loop_ = false;
    long long maxFrames_ = 0, delivered_ = 0;
    int numFrames_ = 0, next_ = 0, laps_ = 0;
    double lapSeconds_ = 0, deviceTime_ = 0;
    std::uint64_t frameNumber_ = 0;
};

}  // namespace rtmsk::plugins
