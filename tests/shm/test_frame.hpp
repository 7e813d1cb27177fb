#pragma once
// The frame the shm tests send: a sequence number, payload derived from it,
// and a checksum over both, so a torn or corrupted frame is always detected.
#include <cstdint>

namespace rtmsk::shm::test {

struct alignas(8) TestFrame {
    std::uint64_t sequence;
    std::uint64_t payload[6];
    std::uint64_t checksum;
};
static_assert(sizeof(TestFrame) == 64);

inline std::uint64_t mix(std::uint64_t x) {
    x ^= x >> 33;
    x *= 0xff51afd7ed558ccdull;
    x ^= x >> 33;
    x *= 0xc4ceb9fe1a85ec53ull;
    return x ^ (x >> 33);
}
inline std::uint64_t checksumOf(const TestFrame& f) {
    std::uint64_t h = mix(f.sequence);
    for (std::uint64_t p : f.payload) h = mix(h ^ p);
    return h;
}
inline void fill(TestFrame& f, std::uint64_t seq) {
    f.sequence = seq;
    for (int i = 0; i < 6; ++i) f.payload[i] = mix(seq * 7 + static_cast<std::uint64_t>(i));
    f.checksum = checksumOf(f);
}
inline bool isIntact(const TestFrame& f) { return f.checksum == checksumOf(f); }

// A frame of another shape, to test that a layout mismatch is refused.
struct alignas(8) OtherFrame {
    std::uint64_t a[4];
};

}  // namespace rtmsk::shm::test
