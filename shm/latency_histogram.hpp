#pragma once
// Log-linear latency histogram in the manner of HdrHistogram: values below
// 2^kSubBits are exact; above, each power of two is split into 2^(kSubBits-1)
// equal buckets, so a reported value is high by less than 2^-(kSubBits-1)
// (0.8 %). Recording is constant time and allocation-free; histograms merge by
// addition, so per-process histograms can be combined.
#include <array>
#include <cstdint>
#include <limits>

namespace rtmsk::shm {

class LatencyHistogram {
public:
    static constexpr int kSubBits = 8;
    static constexpr int kSub = 1 << kSubBits;     // exact below this
    static constexpr int kHalf = kSub / 2;         // buckets per power of two above it
    static constexpr int kBuckets = kSub + (64 - kSubBits) * kHalf;

    void record(std::uint64_t value) {
        ++counts_[static_cast<std::size_t>(indexOf(value))];
        ++total_;
        if (value < min_) min_ = value;
        if (value > max_) max_ = value;
    }
    void merge(const LatencyHistogram& other) {
        for (int i = 0; i < kBuckets; ++i) counts_[static_cast<std::size_t>(i)] += other.counts_[static_cast<std::size_t>(i)];
        total_ += other.total_;
        if (other.min_ < min_) min_ = other.min_;
        if (other.max_ > max_) max_ = other.max_;
    }
    void reset() { *this = LatencyHistogram{}; }
    std::uint64_t getCount() const { return total_; }
    std::uint64_t getMin() const { return total_ ? min_ : 0; }
    std::uint64_t getMax() const { return max_; }
    // The smallest bucket bound below which a fraction p (0..1] of the samples lie.
    std::uint64_t getPercentile(double p) const {
        if (total_ == 0) return 0;
        std::uint64_t wanted = static_cast<std::uint64_t>(p * static_cast<double>(total_));
        if (wanted < 1) wanted = 1;
        std::uint64_t seen = 0;
        for (int i = 0; i < kBuckets; ++i) {
            seen += counts_[static_cast<std::size_t>(i)];
            if (seen >= wanted) return upperValueOf(i) < max_ ? upperValueOf(i) : max_;
        }
        return max_;
    }

    static int indexOf(std::uint64_t v) {
        if (v < static_cast<std::uint64_t>(kSub)) return static_cast<int>(v);
        const int msb = 63 - __builtin_clzll(v);
        const int shift = msb - kSubBits + 1;                       // >= 1
        const int top = static_cast<int>(v >> shift);               // kHalf .. kSub-1
        return kSub + (shift - 1) * kHalf + (top - kHalf);
    }
    static std::uint64_t upperValueOf(int i) {
        if (i < kSub) return static_cast<std::uint64_t>(i);
        const int shift = (i - kSub) / kHalf + 1;
        const std::uint64_t top = static_cast<std::uint64_t>((i - kSub) % kHalf + kHalf);
        return ((top + 1) << shift) - 1;
    }

private:
    std::array<std::uint64_t, kBuckets> counts_{};
    std::uint64_t total_ = 0, min_ = std::numeric_limits<std::uint64_t>::max(), max_ = 0;
};

}  // namespace rtmsk::shm
