#pragma once
// Copies a frame as 8-byte words with relaxed atomic loads/stores. Seqlock
// readers use it so that reading a slot the writer is overwriting is a benign,
// well-defined race (the sequence check then discards the copy).
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace rtmsk::shm {

template <class T>
constexpr bool isWordCopyable() {
    return std::is_trivially_copyable_v<T> && sizeof(T) % 8 == 0 && alignof(T) >= 8;
}

// bytes: a multiple of 8, both 8-byte aligned.
inline void loadWords(const void* src, void* dst, std::size_t bytes) {
    const auto* s = static_cast<const std::uint64_t*>(src);
    auto* d = static_cast<std::uint64_t*>(dst);
    for (std::size_t i = 0; i < bytes / 8; ++i) d[i] = __atomic_load_n(s + i, __ATOMIC_RELAXED);
}

inline void storeWords(const void* src, void* dst, std::size_t bytes) {
    const auto* s = static_cast<const std::uint64_t*>(src);
    auto* d = static_cast<std::uint64_t*>(dst);
    for (std::size_t i = 0; i < bytes / 8; ++i) __atomic_store_n(d + i, s[i], __ATOMIC_RELAXED);
}

template <class T>
void loadWords(const T& src, T& dst) {
    static_assert(isWordCopyable<T>(), "shared frames must be trivially copyable, 8-byte aligned, a multiple of 8 bytes");
    loadWords(&src, &dst, sizeof(T));
}

template <class T>
void storeWords(const T& src, T& dst) {
    static_assert(isWordCopyable<T>(), "shared frames must be trivially copyable, 8-byte aligned, a multiple of 8 bytes");
    storeWords(&src, &dst, sizeof(T));
}

}  // namespace rtmsk::shm
