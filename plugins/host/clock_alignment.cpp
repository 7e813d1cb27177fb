#include "plugins/host/clock_alignment.hpp"

#include <cmath>

namespace rtmsk::plugins {

void ClockAlignment::restart(double deviceTimeS, std::uint64_t arrivalNs) {
    if (started_) ++resets_;
    started_ = true;
    originS_ = deviceTimeS;
    originNs_ = arrivalNs;
    lastX_ = 0;
    slopeNsPerS_ = 1e9;
    interceptNs_ = 0;
    blockStartX_ = 0;
    blockBest_ = {0, 0};
    next_ = 0;
    count_ = 0;
}

void ClockAlignment::update(double deviceTimeS, std::uint64_t arrivalNs) {
    if (!started_ || !std::isfinite(deviceTimeS)) return restart(std::isfinite(deviceTimeS) ? deviceTimeS : 0, arrivalNs);
    const Point p{deviceTimeS - originS_, static_cast<double>(static_cast<std::int64_t>(arrivalNs - originNs_))};
    const double residual = calcResidual(p);
    if (p.x < lastX_ || std::fabs(residual) > kJumpSeconds * 1e9) return restart(deviceTimeS, arrivalNs);
    lastX_ = p.x;
    if (p.x >= blockStartX_ + kBlockSeconds) {
        minima_[static_cast<std::size_t>(next_)] = blockBest_;
        next_ = (next_ + 1) % kWindowBlocks;
        if (count_ < kWindowBlocks) ++count_;
        if (count_ >= 2) fit();
        blockStartX_ = p.x;
        blockBest_ = p;
    } else if (residual < calcResidual(blockBest_)) {
        blockBest_ = p;
    }
    // Offset only, until the rate is fitted: the line sits on the least delay seen.
    if (!isLocked() && residual < 0) interceptNs_ += residual;
}

void ClockAlignment::fit() {
    double mx = 0, my = 0;
    for (int i = 0; i < count_; ++i) {
        mx += minima_[static_cast<std::size_t>(i)].x;
        my += minima_[static_cast<std::size_t>(i)].y;
    }
    mx /= count_;
    my /= count_;
    double sxx = 0, sxy = 0;
    for (int i = 0; i < count_; ++i) {
        const Point& q = minima_[static_cast<std::size_t>(i)];
        sxx += (q.x - mx) * (q.x - mx);
        sxy += (q.x - mx) * (q.y - my);
    }
    if (!(sxx > 0)) return;  // all minima at one device time: nothing to fit a rate to
    slopeNsPerS_ = sxy / sxx;
    interceptNs_ = my - slopeNsPerS_ * mx;
    double lowest = calcResidual(minima_[0]);
    for (int i = 1; i < count_; ++i) lowest = std::fmin(lowest, calcResidual(minima_[static_cast<std::size_t>(i)]));
    interceptNs_ += lowest;
}

std::uint64_t ClockAlignment::calcHostNs(double deviceTimeS) const {
    if (!started_) return 0;
    const double ns = interceptNs_ + slopeNsPerS_ * (deviceTimeS - originS_);
    return originNs_ + static_cast<std::uint64_t>(std::llround(ns));
}

}  // namespace rtmsk::plugins
