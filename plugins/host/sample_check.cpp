#include "plugins/host/sample_check.hpp"

#include <cmath>
#include <limits>

namespace rtmsk::plugins {

SampleCheck::SampleCheck(std::uint32_t numMarkers, std::uint32_t numPlates, std::uint32_t numOrientations)
    : numMarkers_(numMarkers), numPlates_(numPlates), numOrientations_(numOrientations), markers_(3 * std::size_t{numMarkers}),
      plates_(9 * std::size_t{numPlates}), orientations_(4 * std::size_t{numOrientations}),
      angularVelocities_(3 * std::size_t{numOrientations}), accelerations_(3 * std::size_t{numOrientations}) {}

namespace {
// A sensor's 3-vectors, or NaN for each sensor without one; true if a present value was refused.
bool copySensorVectors(const double* in, std::uint32_t sensors, double absurd, double* out) {
    bool refused = false;
    for (std::uint32_t k = 0; k < sensors; ++k) {
        bool missing = !in, bad = false;
        for (int a = 0; a < 3 && in; ++a) {
            const double v = in[3 * std::size_t{k} + static_cast<std::size_t>(a)];
            missing = missing || std::isnan(v);
            bad = bad || !(std::abs(v) <= absurd);
        }
        for (int a = 0; a < 3; ++a)
            out[3 * std::size_t{k} + static_cast<std::size_t>(a)] = missing || bad ? std::numeric_limits<double>::quiet_NaN() : in[3 * std::size_t{k} + static_cast<std::size_t>(a)];
        refused = refused || (bad && !missing);
    }
    return refused;
}
}  // namespace

bool SampleCheck::accept(const rtmsk_driver_sample& s) {
    if ((numMarkers_ > 0 && !s.markers) || (numPlates_ > 0 && !s.plates) || (numOrientations_ > 0 && !s.orientations) ||
        std::isnan(s.device_time_s)) {
        ++faults_.badSamples;
        return false;
    }
    bool replaced = false;
    for (std::uint32_t m = 0; m < numMarkers_; ++m) {
        const double* in = s.markers + 3 * std::size_t{m};
        double* out = markers_.data() + 3 * std::size_t{m};
        bool missing = false, absurd = false;
        for (int a = 0; a < 3; ++a) {
            missing = missing || std::isnan(in[a]);
            absurd = absurd || std::isinf(in[a]) || std::abs(in[a]) > kAbsurdCoordinate;
        }
        for (int a = 0; a < 3; ++a) out[a] = missing || absurd ? std::numeric_limits<double>::quiet_NaN() : in[a];
        replaced = replaced || (absurd && !missing);
    }
    for (std::uint32_t p = 0; p < numPlates_; ++p) {
        const double* in = s.plates + 9 * std::size_t{p};
        double* out = plates_.data() + 9 * std::size_t{p};
        bool bad = false;
        for (int k = 0; k < 9; ++k) bad = bad || !(std::abs(in[k]) <= kAbsurdLoad);  // also NaN
        for (int k = 0; k < 9; ++k) out[k] = bad ? 0.0 : in[k];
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
    if (copySensorVectors(s.angular_velocities, numOrientations_, kAbsurdAngularVelocity, angularVelocities_.data())) replaced = true;
    if (copySensorVectors(s.accelerations, numOrientations_, kAbsurdAcceleration, accelerations_.data())) replaced = true;
    if (replaced) ++faults_.badValues;
    if (hasTime_ && !(s.device_time_s > lastTime_)) ++faults_.timeFaults;
    lastTime_ = s.device_time_s;
    hasTime_ = true;
    return true;
}

}  // namespace rtmsk::plugins
