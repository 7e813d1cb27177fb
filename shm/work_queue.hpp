#pragma once
// (c) Work distribution: one producer, N consumer processes, each frame taken
// by exactly one consumer. A bounded queue with a sequence number per slot
// (after Vyukov's MPMC queue), where a consumer takes a frame by writing its
// pid into the slot's owner word with a CAS, processes it in place, and frees
// the slot. If a consumer dies holding a slot, the producer finds the owner
// gone (no such process, or a zombie) when it comes round to that slot, frees it and
// counts the frame lost: a dead worker never wedges the queue.
// (A consumer that dies between taking the slot and advancing the shared index
// stalls the others only until the producer comes round and reclaims it.)
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <new>
#include <stdexcept>
#include <string>

#include "clock.hpp"
#include "segment.hpp"
#include "wait.hpp"

namespace rtmsk::shm {

template <class T>
class WorkQueue {
public:
    struct alignas(64) Slot {
        std::atomic<std::uint64_t> sequence{0};  // pos: free for the write of pos; pos+1: holds frame pos
        std::atomic<std::int32_t> owner{0};      // pid of the consumer processing it, 0 when none
        T frame;
    };
    struct Control {
        alignas(64) std::atomic<std::uint64_t> enqueuePos{0};
        alignas(64) std::atomic<std::uint64_t> dequeuePos{0};
        alignas(64) std::atomic<std::uint64_t> reclaimed{0};  // frames lost with a dead consumer
        WakeBlock dataReady, spaceFree;
    };

    static WorkQueue create(const std::string& instance, const std::string& channel, std::uint32_t capacity, const CreateOptions& o = {}) {
        if (capacity < 2 || (capacity & (capacity - 1))) throw std::invalid_argument("queue capacity must be a power of two >= 2");
        Geometry g{ChannelKind::WorkQueue, capacity, sizeof(Control) + std::uint64_t{capacity} * sizeof(Slot)};
        Segment seg = Segment::create(instance, channel, g, makeFingerprint<T, Slot>(), o);
        new (seg.updPayload()) Control{};
        auto* s = reinterpret_cast<Slot*>(static_cast<char*>(seg.updPayload()) + sizeof(Control));
        for (std::uint32_t i = 0; i < capacity; ++i) {
            new (&s[i]) Slot{};
            s[i].sequence.store(i, std::memory_order_relaxed);
        }
        seg.publishLayout();
        return WorkQueue(std::move(seg));
    }
    static WorkQueue attach(const std::string& instance, const std::string& channel) {
        return WorkQueue(Segment::attach(instance, channel, ChannelKind::WorkQueue, makeFingerprint<T, Slot>(), Access::ReadWrite));
    }

    // ---- producer --------------------------------------------------------------
    T* tryClaim() {
        Control& c = control();
        const std::uint64_t pos = c.enqueuePos.load(std::memory_order_relaxed);
        Slot& s = slots()[pos & mask_];
        // SYNC POINT: acquire pairs with the consumer's release of the sequence in finish().
        const std::uint64_t seq = s.sequence.load(std::memory_order_acquire);
        if (seq == pos) {
            stuckSinceNs_ = 0;
            return &s.frame;
        }
        // Still holding frame pos - capacity: a live worker will free it soon, or
        // its worker died. Looking at /proc costs syscalls, so only when the
        // slot has been stuck for a while, and then every few milliseconds.
        const std::int32_t owner = s.owner.load(std::memory_order_acquire);
        if (owner == 0) return nullptr;
        const std::uint64_t now = monotonicNanos();
        if (stuckSinceNs_ == 0) stuckSinceNs_ = now;
        if (now - stuckSinceNs_ < kLivenessCheckNs || now - lastLivenessCheckNs_ < kLivenessCheckNs) return nullptr;
        lastLivenessCheckNs_ = now;
        if (isProcessAlive(owner)) return nullptr;
        s.owner.store(0, std::memory_order_relaxed);
        s.sequence.store(pos, std::memory_order_relaxed);
        c.reclaimed.fetch_add(1, std::memory_order_relaxed);
        stuckSinceNs_ = 0;
        return &s.frame;
    }
    T* claim(WaitStrategy w, std::uint64_t deadlineNs = 0) {
        T* slot = nullptr;
        waitUntil(control().spaceFree, w, deadlineNs, [&] { return (slot = tryClaim()) != nullptr; });
        return slot;
    }
    void publish() {
        Control& c = control();
        const std::uint64_t pos = c.enqueuePos.load(std::memory_order_relaxed);
        // SYNC POINT: release pairs with the consumer's acquire of the sequence in tryTake().
        slots()[pos & mask_].sequence.store(pos + 1, std::memory_order_release);
        c.enqueuePos.store(pos + 1, std::memory_order_relaxed);
        notify(c.dataReady);
    }

    // ---- consumers -------------------------------------------------------------
    struct Taken {
        T* frame = nullptr;
        std::uint64_t position = 0;
    };
    // Takes one frame or returns {nullptr}. The frame stays valid until finish().
    Taken tryTake() {
        Control& c = control();
        const std::int32_t me = getpid();
        for (;;) {
            // SYNC POINT: acquire pairs with the CAS that advanced dequeuePos.
            std::uint64_t pos = c.dequeuePos.load(std::memory_order_acquire);
            Slot& s = slots()[pos & mask_];
            // SYNC POINT: acquire pairs with the producer's release in publish().
            const std::uint64_t seq = s.sequence.load(std::memory_order_acquire);
            if (seq < pos + 1) return {};  // empty
            if (seq > pos + 1) {           // taken and recycled already: help the index along
                c.dequeuePos.compare_exchange_strong(pos, pos + 1, std::memory_order_acq_rel);
                continue;
            }
            std::int32_t expected = 0;
            if (!s.owner.compare_exchange_strong(expected, me, std::memory_order_acq_rel)) {
                // Owned: by the consumer that took frame pos (it advances the index
                // itself), or for an instant by one that read a stale index and
                // will let go. Never skip it here: that could skip a frame.
                cpuRelax();
                continue;
            }
            // We own the slot; make sure it still holds frame pos (it cannot change while we own it).
            if (s.sequence.load(std::memory_order_acquire) != pos + 1) {
                s.owner.store(0, std::memory_order_release);
                continue;
            }
            c.dequeuePos.compare_exchange_strong(pos, pos + 1, std::memory_order_acq_rel);
            return {&s.frame, pos};
        }
    }
    Taken take(WaitStrategy w, std::uint64_t deadlineNs = 0) {
        Taken t;
        waitUntil(control().dataReady, w, deadlineNs, [&] { return (t = tryTake()).frame != nullptr; });
        return t;
    }
    void finish(const Taken& t) {
        Slot& s = slots()[t.position & mask_];
        // Free for the producer first, then give up ownership, so no other
        // consumer can take the same frame in between.
        // SYNC POINT: release pairs with the producer's acquire in tryClaim().
        s.sequence.store(t.position + capacity_, std::memory_order_release);
        s.owner.store(0, std::memory_order_release);
        notify(control().spaceFree);
    }

    std::uint64_t getReclaimed() { return control().reclaimed.load(std::memory_order_relaxed); }
    Segment& updSegment() { return segment_; }

private:
    explicit WorkQueue(Segment s) : segment_(std::move(s)), capacity_(segment_.getHeader().geometry.capacity), mask_(capacity_ - 1) {}
    Control& control() { return *static_cast<Control*>(segment_.updPayload()); }
    Slot* slots() { return reinterpret_cast<Slot*>(static_cast<char*>(segment_.updPayload()) + sizeof(Control)); }
    static constexpr std::uint64_t kLivenessCheckNs = 5'000'000;
    Segment segment_;
    std::uint32_t capacity_, mask_;
    std::uint64_t stuckSinceNs_ = 0, lastLivenessCheckNs_ = 0;  // producer-local
};

}  // namespace rtmsk::shm
