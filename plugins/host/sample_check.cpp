#include "plugins/host/sample_check.hpp"

#include <cmath>
#include <limits>

namespace rtmsk::plugins {

SampleCheck::SampleCheck(std::uint32_t numMarkers, std::uint32_t numPlates)
    : numMarkers_(numMarkers), numPlates_(numPlates), markers_(3 * std::size_t{numMarkers}), plates_(9 * std::size_t{numPlates}) {}

bool SampleCheck::accept(const rtmsk_driver_sample& s) {
    if ((numMarkers_ > 0 && !s.markers) || (numPlates_ > 0 && !s.plates) || std::isnan(s.device_time_s)) {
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
    if (replaced) ++faults_.badValues;
    if (hasTime_ && !(s.device_time_s > lastTime_)) ++faults_.timeFaults;
    lastTime_ = s.device_time_s;
    hasTime_ = true;
    return true;
}

}  // namespace rtmsk::plugins
