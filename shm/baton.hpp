#pragma once
// (e) Baton: the right to do a job that moves between processes, and the
// state that travels with it. At most one process holds it. Taking it never
// waits: a process that finds it held goes on with its own work, and the
// holder, which re-checks for work after it lets go (release()), does the
// job for it. So a job that whichever process is free may do (the stages
// after IK, done by the IK worker that finished the next frame) needs no
// process of its own and no wake-up.
//
// The state block travels with the baton: a holder writes it before it lets
// go; the next holder reads it only when someone else held the baton since
// it last did (Taken::Moved), else its own copy is current (Taken::Same).
// A holder that dies keeps the baton: whoever reaps it (the supervisor) calls
// reclaimFrom(pid), which frees it and marks the state lost (Taken::Lost:
// the next holder starts the job's state afresh, as after a restart).
#include <unistd.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <new>
#include <string>

#include "segment.hpp"

namespace rtmsk::shm {

class Baton {
public:
    struct Control {
        alignas(64) std::atomic<std::int32_t> holder{0};  // pid, 0: free
        std::atomic<std::int32_t> lastHolder{0};          // the pid that released it last
        std::atomic<std::uint32_t> stateLost{0};          // a holder died with it (reclaimFrom)
        std::atomic<std::uint64_t> moves{0};              // times it was taken by another process than the last holder
    };                                                    // the state block follows, on a line of its own
    static_assert(std::atomic<std::int32_t>::is_always_lock_free && std::atomic<std::uint64_t>::is_always_lock_free);

    enum class Taken {
        No,     // another process holds it
        Same,   // this process held it last: its own copy of the state is current
        Moved,  // another process held it since: read the state block
        Lost,   // its last holder died holding it: start the state afresh
    };

    static Baton create(const std::string& instance, const std::string& channel, std::uint32_t stateBytes, const CreateOptions& o = {}) {
        Geometry g{ChannelKind::Baton, 1, kStateOffset + std::uint64_t{roundUpToCacheLine(stateBytes)}};
        Segment seg = Segment::create(instance, channel, g, fingerprint(stateBytes), o);
        new (seg.updPayload()) Control{};
        seg.publishLayout();
        return Baton(std::move(seg), stateBytes);
    }
    static Baton attach(const std::string& instance, const std::string& channel, std::uint32_t stateBytes) {
        return Baton(Segment::attach(instance, channel, ChannelKind::Baton, fingerprint(stateBytes), Access::ReadWrite), stateBytes);
    }

    // [rt] Takes the baton if it is free; never waits.
    [[nodiscard]] Taken tryAcquire() {
        Control& c = control();
        // SYNC POINT: seq_cst fence, pairs with the one in release(): what this
        // process published before trying (a frame in its ring) is seen by a
        // holder that lets go after this attempt fails, or this attempt sees
        // the baton free.
        std::atomic_thread_fence(std::memory_order_seq_cst);
        std::int32_t free = 0;
        // SYNC POINT: acquire pairs with the release store of holder in
        // release() and reclaimFrom(): the last holder's state block and
        // everything it published are visible.
        if (c.holder.load(std::memory_order_relaxed) != 0 || !c.holder.compare_exchange_strong(free, pid_, std::memory_order_acquire))
            return Taken::No;
        const bool first = !heldBefore_;
        heldBefore_ = true;
        if (c.stateLost.exchange(0, std::memory_order_relaxed)) {
            c.moves.fetch_add(1, std::memory_order_relaxed);
            return Taken::Lost;
        }
        if (!first && c.lastHolder.load(std::memory_order_relaxed) == pid_) return Taken::Same;
        if (c.lastHolder.load(std::memory_order_relaxed) != pid_) c.moves.fetch_add(1, std::memory_order_relaxed);
        return Taken::Moved;
    }
    // [rt] Lets go, the state block written. Then re-check for work that a
    // process whose tryAcquire failed meanwhile left (and take it again).
    void release() {
        Control& c = control();
        c.lastHolder.store(pid_, std::memory_order_relaxed);
        // SYNC POINT: release pairs with the acquire CAS in tryAcquire().
        c.holder.store(0, std::memory_order_release);
        // SYNC POINT: seq_cst fence, pairs with the one in tryAcquire() (see there).
        std::atomic_thread_fence(std::memory_order_seq_cst);
    }
    // Frees a baton that the dead process `pid` held, its state marked lost;
    // false when `pid` did not hold it. Only for a process known dead (reaped).
    bool reclaimFrom(pid_t pid) {
        Control& c = control();
        if (pid <= 0 || c.holder.load(std::memory_order_acquire) != pid) return false;
        c.stateLost.store(1, std::memory_order_relaxed);
        // SYNC POINT: release pairs with the acquire CAS in tryAcquire(): the next holder sees stateLost.
        c.holder.store(0, std::memory_order_release);
        return true;
    }

    std::byte* updState() { return reinterpret_cast<std::byte*>(static_cast<char*>(segment_.updPayload()) + kStateOffset); }
    std::uint32_t getStateBytes() const { return stateBytes_; }
    std::int32_t getHolder() { return control().holder.load(std::memory_order_relaxed); }
    std::uint64_t getMoves() { return control().moves.load(std::memory_order_relaxed); }
    Segment& updSegment() { return segment_; }

private:
    static constexpr std::uint32_t kStateOffset = (sizeof(Control) + 63) / 64 * 64;
    static AbiFingerprint fingerprint(std::uint32_t stateBytes) {
        return makeFingerprint<Control>(sizeof(Control), kStateOffset + roundUpToCacheLine(stateBytes), alignof(Control));
    }
    Baton(Segment s, std::uint32_t stateBytes)
        : segment_(std::move(s)), stateBytes_(stateBytes), pid_(static_cast<std::int32_t>(getpid())) {}
    Control& control() { return *static_cast<Control*>(segment_.updPayload()); }
    Segment segment_;
    std::uint32_t stateBytes_;
    std::int32_t pid_;
    bool heldBefore_ = false;  // a new process's stage copies are fresh: its first take reads the block
};

}  // namespace rtmsk::shm
