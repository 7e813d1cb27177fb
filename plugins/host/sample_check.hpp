#pragma once
// The check of every sample a driver hands over, at the ABI boundary: the
// driver is somebody else's code, so nothing it returns is trusted.
//   - a sample without its marker or plate array, or with a NaN or infinite
//     time: refused;
//   - a marker coordinate that is infinite or beyond kAbsurdCoordinate: that
//     marker is missing in this sample (NaN, as the ABI spells missing);
//   - a plate value that is not finite or beyond kAbsurdLoad: that plate
//     carries no load in this sample;
//   - an orientation whose norm is not within kRotationNormTolerance of 1:
//     that sensor has no orientation in this sample (the others are normalised);
//   - an angular velocity or acceleration (ABI 1.3) that is not finite or
//     beyond kAbsurdAngularVelocity / kAbsurdAcceleration: none for that
//     sensor this sample (NaN); a driver that delivers none gives NaN throughout;
//   - plate samples (ABI 1.4) more than RTMSK_MAX_PLATE_SAMPLES, without
//     their array, or whose interval is not positive or spans more than
//     kMaxPlateSpanS: none this frame (plates[] alone); a plate's sample that is
//     not finite or beyond kAbsurdLoad: NaN (the contact detector skips it);
//   - a time that does not increase: passed on (the filter re-initialises),
//     but counted.
// Each is counted; none is fatal. Allocates nothing after construction.
#include <cstdint>
#include <vector>

#include "rtmsk/driver.h"

namespace rtmsk::plugins {

struct SampleFaults {
    std::uint64_t badSamples = 0;  // refused whole
    std::uint64_t badValues = 0;   // markers or plates replaced in an accepted sample
    std::uint64_t timeFaults = 0;  // accepted with a time that did not increase
};

class SampleCheck {
public:
    static constexpr double kAbsurdCoordinate = 1e3;  // m: no lab is a kilometre wide
    static constexpr double kAbsurdLoad = 1e6;        // N, m or N m: far beyond any force plate's range
    static constexpr double kRotationNormTolerance = 0.1;  // a quaternion further from unit norm is no rotation
    static constexpr double kAbsurdAngularVelocity = 1e3;  // rad/s: 160 turns a second; gyroscopes saturate far below
    static constexpr double kAbsurdAcceleration = 1e4;     // m/s^2: 1000 g; high-g accelerometers stop at a few hundred
    static constexpr double kMaxPlateSpanS = 1.0;          // a frame's plate samples span less than a second (1 Hz markers)

    SampleCheck(std::uint32_t numMarkers, std::uint32_t numPlates, std::uint32_t numOrientations = 0);
    // True if the sample is usable; then getMarkers() and getPlates() hold its
    // values (driver order) with the replacements above.
    bool accept(const rtmsk_driver_sample& sample);
    const double* getMarkers() const { return markers_.data(); }
    const double* getPlates() const { return plates_.data(); }
    bool isPlateValid(std::uint32_t plate) const { return plateValid_[plate] != 0; }  // false: replaced by no load this sample
    const double* getOrientations() const { return orientations_.data(); }  // 4 per sensor, w x y z
    const double* getAngularVelocities() const { return angularVelocities_.data(); }  // 3 per sensor, rad/s, sensor frame
    const double* getAccelerations() const { return accelerations_.data(); }          // 3 per sensor, m/s^2, sensor frame
    // The frame's plate samples (ABI 1.4): getPlateSampleCount() * plates * 9, oldest first; none from an older driver.
    std::uint32_t getPlateSampleCount() const { return plateSampleCount_; }
    double getPlateSampleIntervalS() const { return plateSampleIntervalS_; }
    const double* getPlateSamples() const { return plateSamples_.data(); }
    const SampleFaults& getFaults() const { return faults_; }

private:
    std::uint32_t numMarkers_, numPlates_, numOrientations_;
    std::vector<double> markers_, plates_, orientations_, angularVelocities_, accelerations_, plateSamples_;
    std::uint32_t plateSampleCount_ = 0;
    double plateSampleIntervalS_ = 0;
    std::vector<char> plateValid_;  // per plate, this sample
    double lastTime_ = 0;
    bool hasTime_ = false;
    SampleFaults faults_;
};

}  // namespace rtmsk::plugins
