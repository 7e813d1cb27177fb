#pragma once
// How an endpoint waits for its peer. Dedicated cores spin; shared machines
// (a laptop, the 2-core CI box) must not burn a core, so they spin briefly and
// then sleep on a process-shared futex, or sleep at once.
#include <linux/futex.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>

#include "clock.hpp"

namespace rtmsk::shm {

enum class WaitStrategy { BusySpin, SpinThenFutex, Blocking };

// The part of a channel's shared control block that waiting uses: writers
// bump `word` and wake sleepers when `sleepers` is non-zero.
struct alignas(64) WakeBlock {
    std::atomic<std::uint32_t> word{0};
    std::atomic<std::uint32_t> sleepers{0};
    std::atomic<std::uint32_t> asleepMask{0};  // a queue's consumers asleep, by their bit (notifyLowestSleeper)
};
static_assert(std::atomic<std::uint32_t>::is_always_lock_free);

inline void futexWait(std::atomic<std::uint32_t>& word, std::uint32_t expected, std::uint64_t timeoutNs) {
    timespec ts{static_cast<time_t>(timeoutNs / 1000000000ull), static_cast<long>(timeoutNs % 1000000000ull)};
    // Not FUTEX_PRIVATE: the word lives in shared memory mapped by several processes.
    syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&word), FUTEX_WAIT, expected, &ts, nullptr, 0);
}

inline void futexWake(std::atomic<std::uint32_t>& word, int count) {
    syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&word), FUTEX_WAKE, count, nullptr, nullptr, 0);
}

// A waiter that only a wake naming one of its bits (or a plain futexWake) wakes; untilNs: absolute, CLOCK_MONOTONIC.
inline void futexWaitBitset(std::atomic<std::uint32_t>& word, std::uint32_t expected, std::uint64_t untilNs, std::uint32_t bitset) {
    timespec ts{static_cast<time_t>(untilNs / 1000000000ull), static_cast<long>(untilNs % 1000000000ull)};
    syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&word), FUTEX_WAIT_BITSET, expected, &ts, nullptr, bitset);
}
// How many waiters it woke.
inline long futexWakeBitset(std::atomic<std::uint32_t>& word, int count, std::uint32_t bitset) {
    return syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&word), FUTEX_WAKE_BITSET, count, nullptr, nullptr, bitset);
}

// Writer side: after publishing. A syscall only when somebody sleeps: a
// waiter of the channel itself, or one of the read-only waiters counted in
// `readOnlySleepers` (which cannot write the channel's block).
inline void notify(WakeBlock& w, const std::atomic<std::uint32_t>* readOnlySleepers = nullptr) {
    // SYNC POINT: release pairs with the acquire load of `word` in waitUntil.
    w.word.fetch_add(1, std::memory_order_release);
    // SYNC POINT: seq_cst pairs with the sleepers' seq_cst increments in waitUntil (each side sees the other's write or its effect).
    if (w.sleepers.load(std::memory_order_seq_cst) != 0 || (readOnlySleepers && readOnlySleepers->load(std::memory_order_seq_cst) != 0))
        futexWake(w.word, 0x7fffffff);
}

// As notify(), for a queue whose every item one consumer takes: wakes one
// sleeping consumer, the lowest-numbered one asleep. Waking the others would
// only have them find nothing and sleep again (on two shared cores taking
// the CPU from the one that does the work); and while the first consumer
// keeps up, every item is its own, so its caches and its warm start stay
// with the stream. An item that comes while it works wakes the next.
inline void notifyLowestSleeper(WakeBlock& w) {
    // SYNC POINT: release pairs with the acquire load of `word` in waitUntil.
    w.word.fetch_add(1, std::memory_order_release);
    // A consumer that set its bit but is already waking (or not yet asleep)
    // wakes no one: try the next; each re-checks before it sleeps again.
    for (std::uint32_t asleep = w.asleepMask.load(std::memory_order_seq_cst); asleep; asleep &= asleep - 1)
        if (futexWakeBitset(w.word, 1, asleep & (~asleep + 1)) > 0) return;
}

// How long SpinThenFutex spins before it sleeps, per process, set by the
// process for the core it runs on (setSpinBudget). On a shared core: long
// enough to catch a peer that publishes within a hop (a busy-spin hop is
// 0.25 us), short enough that a stage woken onto the same CPU does not wait
// behind the spin (2000 pauses, about 40 us, did). On a core of its own
// (isolated), nothing else wants the CPU: spinning longer catches more
// hand-offs without a wake-up and costs only power.
inline constexpr std::uint64_t kSharedCoreSpinNs = 2000, kOwnCoreSpinNs = 50000;
inline std::atomic<std::uint64_t>& updSpinBudget() {
    static std::atomic<std::uint64_t> budgetNs{kSharedCoreSpinNs};
    return budgetNs;
}
inline void setSpinBudget(std::uint64_t ns) { updSpinBudget().store(ns, std::memory_order_relaxed); }
inline std::uint64_t getSpinBudget() { return updSpinBudget().load(std::memory_order_relaxed); }

inline void cpuRelax() { __builtin_ia32_pause(); }

// Waits until ready() or the deadline (monotonic ns; 0 = forever). ready() may
// consume what it finds (take a frame): once it returns true it is not called again.
// A read-only observer cannot announce itself in the block (its mapping is
// read-only): it counts itself in `readOnlySleepers` (a word of its own
// the writer reads, broadcast_ring.hpp), or without one sleeps in bounded
// 2 ms slices and re-checks, seen up to 2 ms late.
// consumer >= 0: the waiter is that consumer of a queue (0..31), woken on
// its own by notifyLowestSleeper.
template <class Ready>
bool waitUntil(WakeBlock& w, WaitStrategy strategy, std::uint64_t deadlineNs, Ready ready, bool readOnly = false, int consumer = -1,
               std::atomic<std::uint32_t>* readOnlySleepers = nullptr) {
    for (;;) {
        if (strategy == WaitStrategy::BusySpin) {
            for (int i = 0; i < (1 << 30); ++i) {
                if (ready()) return true;
                cpuRelax();
                if ((i & 1023) == 1023 && deadlineNs && monotonicNanos() >= deadlineNs) return ready();
            }
        } else if (strategy == WaitStrategy::SpinThenFutex) {
            // Bounded by time, not by a count of pauses (whose length differs tenfold between CPUs).
            const std::uint64_t spinUntil = monotonicNanos() + getSpinBudget();
            for (int i = 1;; ++i) {
                if (ready()) return true;
                cpuRelax();
                if ((i & 15) == 0 && monotonicNanos() >= spinUntil) break;
            }
        }
        if (ready()) return true;
        const std::uint64_t now = monotonicNanos();
        if (deadlineNs && now >= deadlineNs) return false;
        if (strategy == WaitStrategy::BusySpin) continue;
        const std::uint32_t seen = w.word.load(std::memory_order_acquire);
        const std::uint32_t bit = consumer >= 0 ? 1u << consumer : 0;
        std::atomic<std::uint32_t>* const announced = readOnly ? readOnlySleepers : &w.sleepers;
        if (bit) w.asleepMask.fetch_or(bit, std::memory_order_seq_cst);
        else if (announced) announced->fetch_add(1, std::memory_order_seq_cst);
        // Re-check after announcing ourselves, so a publish in between is not
        // missed. ready() may consume (take a frame), so a true here must be returned.
        const bool readyNow = ready();
        if (!readyNow) {
            std::uint64_t slice = 2000000;  // 2 ms: bounded, so a dead peer cannot strand us
            if (deadlineNs && deadlineNs - now < slice) slice = deadlineNs - now;
            if (bit) futexWaitBitset(w.word, seen, now + slice, bit);
            else futexWait(w.word, seen, slice);
        }
        if (bit) w.asleepMask.fetch_and(~bit, std::memory_order_seq_cst);
        else if (announced) announced->fetch_sub(1, std::memory_order_seq_cst);
        if (readyNow) return true;
    }
}

}  // namespace rtmsk::shm
