#include "plugins/host/sample_check.hpp"

#include <cmath>
#include <limits>

namespace rtmsk::plugins {

SampleCheck::SampleCheck(std::uint32_t numMarkers, std::uint32_t numPlates, std::uint32_t numOrientations)
    : numMarkers_(numMarkers), numPlates_(numPlates), numOrientations_(numOrientations), markers_(3 * std::size_t{numMarkers}),
      plates_(9 * std::size_t{numPlates}), orientations_(4 * std::size_t{numOrientations}),
      angularVelocities_(3 * std::size_t{numOrientations}), accelerations_(3 * std::size_t{numOrientations}),
      plateSamples_(RTMSK_MAX_PLATE_SAMPLES * 9 * std::size_t{numPlates}), plateValid_(numPlates, 1) {}

namespace {
// `count` 3-vectors (markers, a sensor's rates): each copied, or NaN where
// any part is NaN (missing), not finite or beyond `absurd` (refused); all NaN
// when `in` is NULL (not delivered). True if a present vector was refused.
bool checkVectors(const double* in, std::uint32_t count, double absurd, double* out) {
    bool refused = false;
    for (std::uint32_t k = 0; k < count; ++k) {
        const double* v = in ? in + 3 * std::size_t{k} : nullptr;
        bool missing = !v, bad = false;
        for (int a = 0; a < 3 && v; ++a) {
            missing = missing || std::isnan(v[a]);
            bad = bad || !(std::abs(v[a]) <= absurd);
        }
        for (int a = 0; a < 3; ++a) out[3 * std::size_t{k} + static_cast<std::size_t>(a)] = missing || bad ? std::numeric_limits<double>::quiet_NaN() : v[a];
        refused = refused || (bad && !missing);
    }
    return refused;
}
// A plate's 9 values copied, or all `replacement` when any is not finite or
// beyond SampleCheck::kAbsurdLoad (NaN too). True if refused.
bool checkLoad(const double* in, double replacement, double* out) {
    bool bad = false;
    for (int k = 0; k < 9; ++k) bad = bad || !(std::abs(in[k]) <= SampleCheck::kAbsurdLoad);
    for (int k = 0; k < 9; ++k) out[k] = bad ? replacement : in[k];
    return bad;
}
}  // namespace

bool SampleCheck::accept(const rtmsk_driver_sample& s) {
    if ((numMarkers_ > 0 && !s.markers) || (numPlates_ > 0 && !s.plates) || (numOrientations_ > 0 && !s.orientations) ||
        !std::isfinite(s.device_time_s)) {  // a NaN or infinite time cannot be placed (a driver's -inf, a Motive impostor's Inf)
        ++faults_.badSamples;
        return false;
    }
    bool replaced = checkVectors(s.markers, numMarkers_, kAbsurdCoordinate, markers_.data());
    for (std::uint32_t p = 0; p < numPlates_; ++p) {
        const bool bad = checkLoad(s.plates + 9 * std::size_t{p}, 0.0, plates_.data() + 9 * std::size_t{p});  // no load
        plateValid_[p] = !bad;
        replaced = replaced || bad;
    }
    for (std::uint32_t k = 0; k < numOrientations_; ++k) {
        const double* in = s.orientations + 4 * std::size_t{k};
        double* out = orientations_.data() + 4 * std::size_t{k};
        const double norm = std::sqrt(in[0] * in[0] + in[1] * in[1] + in[2] * in[2] + in[3] * in[3]);
        const bool missing = std::isnan(in[0]) || std::isnan(in[1]) || std::isnan(in[2]) || std::isnan(in[3]);
        const bool rotation = std::abs(norm - 1) < kRotationNormTolerance;  // also false for infinities
        for (int a = 0; a < 4; ++a) out[a] = rotation ? in[a] / norm : std::numeric_limits<double>::quiet_NaN();
        replaced = replaced || (!rotation && !missing);
    }
    // 1.4: every plate sample of the frame; a plate's sample that is not finite or absurd is NaN (the contact detector skips it).
    plateSampleCount_ = 0;
    if (numPlates_ > 0 && s.plate_sample_count > 0) {
        if (s.plate_sample_count > RTMSK_MAX_PLATE_SAMPLES || !s.plate_samples ||
            !(s.plate_sample_interval_s > 0 && s.plate_sample_interval_s * s.plate_sample_count <= kMaxPlateSpanS)) {
            replaced = true;  // refused whole: plates[] alone this frame
        } else {
            plateSampleCount_ = s.plate_sample_count;
            plateSampleIntervalS_ = s.plate_sample_interval_s;
            for (std::size_t p = 0; p < std::size_t{plateSampleCount_} * numPlates_; ++p)
                if (checkLoad(s.plate_samples + 9 * p, std::numeric_limits<double>::quiet_NaN(), plateSamples_.data() + 9 * p)) replaced = true;
        }
    }
    if (checkVectors(s.angular_velocities, numOrientations_, kAbsurdAngularVelocity, angularVelocities_.data())) replaced = true;
    if (checkVectors(s.accelerations, numOrientations_, kAbsurdAcceleration, accelerations_.data())) replaced = true;
    if (replaced) ++faults_.badValues;
    if (hasTime_ && !(s.device_time_s > lastTime_)) ++faults_.timeFaults;
    lastTime_ = s.device_time_s;
    hasTime_ = true;
    return true;
}

}  // namespace rtmsk::plugins
