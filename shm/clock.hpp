#pragma once
// Monotonic nanosecond time stamps, the time base of every frame.
#include <time.h>

#include <cstdint>

namespace rtmsk::shm {

// CLOCK_MONOTONIC in ns; a vDSO call, no syscall on Linux x86-64.
inline std::uint64_t monotonicNanos() {
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(ts.tv_nsec);
}

}  // namespace rtmsk::shm
