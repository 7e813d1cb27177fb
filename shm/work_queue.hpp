#pragma once
// (c) Work distribution: one producer, N consumer processes, each frame taken
// by exactly one consumer. A bounded queue with a sequence number per slot
// (Vyukov's MPMC queue): a consumer takes frame pos by advancing the shared
// dequeue index from pos to pos + 1 with a CAS, processes the frame in place,
// and frees the slot. Before that CAS it records in its own registry entry
// which position it is taking, so if it dies holding a frame the producer,
// when it comes round to that slot, finds the owner gone (no such process, or
// a zombie), frees the slot and counts the frame lost: a dead worker never
// wedges the queue. A consumer that holds a frame past the producer's hold
// deadline (frozen by SIGSTOP, starved) loses it the same way: the producer
// takes the slot back, and the late consumer learns it from finish() (and can
// ask isStillHeld() before trusting what it read). Frames are T, or T
// followed by arrays whose size is fixed when the queue is created.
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
    // A slot: its sequence on a cache line of its own, then the frame.
    struct alignas(64) SlotHead {
        std::atomic<std::uint64_t> sequence{0};  // pos: free for the write of pos; pos+1: holds frame pos
    };
    static constexpr int kMaxConsumers = 32;
    static constexpr std::uint64_t kNoPosition = ~0ull;
    // One entry per attached consumer: who it is and which position it is taking.
    struct alignas(64) ConsumerEntry {
        std::atomic<std::int32_t> pid{0};
        std::atomic<std::uint64_t> taking{kNoPosition};
        std::atomic<std::uint64_t> takenAtNs{0};  // when it took that position
    };
    struct Control {
        alignas(64) std::atomic<std::uint64_t> enqueuePos{0};
        alignas(64) std::atomic<std::uint64_t> dequeuePos{0};
        alignas(64) std::atomic<std::uint64_t> reclaimed{0};  // frames lost with a dead consumer
        WakeBlock dataReady, spaceFree;
        ConsumerEntry consumers[kMaxConsumers];
    };

    static WorkQueue create(const std::string& instance, const std::string& channel, std::uint32_t capacity,
                            std::uint32_t frameBytes = sizeof(T), const CreateOptions& o = {}) {
        if (capacity < 2 || (capacity & (capacity - 1))) throw std::invalid_argument("queue capacity must be a power of two >= 2");
        const std::uint32_t slot = slotBytesFor(checkFrameBytes<T>(frameBytes));
        Geometry g{ChannelKind::WorkQueue, capacity, sizeof(Control) + std::uint64_t{capacity} * slot};
        Segment seg = Segment::create(instance, channel, g, fingerprint(frameBytes), o);
        new (seg.updPayload()) Control{};
        WorkQueue q(std::move(seg), frameBytes);
        for (std::uint32_t i = 0; i < capacity; ++i) {
            new (&q.headAt(i)) SlotHead{};
            q.headAt(i).sequence.store(i, std::memory_order_relaxed);
        }
        q.segment_.publishLayout();
        return q;
    }
    // A consumer: takes a registry entry (a dead consumer's entry is reused).
    static WorkQueue attach(const std::string& instance, const std::string& channel, std::uint32_t frameBytes = sizeof(T)) {
        WorkQueue q(Segment::attach(instance, channel, ChannelKind::WorkQueue, fingerprint(frameBytes), Access::ReadWrite), frameBytes);
        const std::int32_t me = getpid();
        for (int i = 0; i < kMaxConsumers && q.me_ < 0; ++i) {
            ConsumerEntry& e = q.control().consumers[i];
            std::int32_t pid = e.pid.load(std::memory_order_acquire);
            if (pid != 0 && isProcessAlive(pid)) continue;
            // A dead consumer's entry is free once the frame it named is no longer held.
            const std::uint64_t taking = e.taking.load(std::memory_order_acquire);
            if (taking != kNoPosition && q.headAt(taking).sequence.load(std::memory_order_acquire) == taking + 1) continue;
            if (e.pid.compare_exchange_strong(pid, me, std::memory_order_acq_rel)) q.me_ = i;
        }
        if (q.me_ < 0) throw std::runtime_error("work queue " + q.segment_.getName() + ": more than " + std::to_string(kMaxConsumers) + " consumers");
        return q;
    }

    // ---- producer --------------------------------------------------------------
    [[nodiscard]] T* tryClaim() {
        Control& c = control();
        const std::uint64_t pos = c.enqueuePos.load(std::memory_order_relaxed);
        SlotHead& s = headAt(pos);
        // SYNC POINT: acquire pairs with the consumer's release of the sequence in finish().
        const std::uint64_t seq = s.sequence.load(std::memory_order_acquire);
        if (seq == pos) {
            stuckSinceNs_ = 0;
            return &frameAt(pos);
        }
        // Still holding frame pos - capacity: not taken yet (the queue is full),
        // or taken by a consumer that is working on it or died. Looking at /proc
        // costs syscalls, so only after the slot has been stuck a while.
        const std::uint64_t held = pos - capacity_;
        if (c.dequeuePos.load(std::memory_order_acquire) <= held) return nullptr;  // not taken: full
        const std::uint64_t now = monotonicNanos();
        // Held past the deadline: taken back whether its holder lives or not
        // (no syscall needed to decide).
        if (holdDeadlineNs_) {
            // Every consumer naming it must be late: one that lost the race
            // for it may still name it, with an older time than the holder's.
            bool named = false, late = true;
            for (ConsumerEntry& e : c.consumers)
                if (e.taking.load(std::memory_order_acquire) == held) {
                    named = true;
                    late = late && now - e.takenAtNs.load(std::memory_order_relaxed) > holdDeadlineNs_;
                }
            if (named && late) return reclaim(pos, held);
        }
        if (stuckSinceNs_ == 0) stuckSinceNs_ = now;
        if (now - stuckSinceNs_ < kLivenessCheckNs || now - lastLivenessCheckNs_ < kLivenessCheckNs) return nullptr;
        lastLivenessCheckNs_ = now;
        // A consumer that lost a race may still name `held` although another one
        // took it: reclaim only if every consumer naming it is gone.
        bool named = false;
        for (ConsumerEntry& e : c.consumers) {
            if (e.taking.load(std::memory_order_acquire) != held) continue;
            if (isProcessAlive(e.pid.load(std::memory_order_acquire))) return nullptr;
            named = true;
        }
        if (!named) return nullptr;
        return reclaim(pos, held);
    }
    // Producer: a frame a consumer holds longer than this is taken back (0: never).
    void setHoldDeadline(std::uint64_t ns) { holdDeadlineNs_ = ns; }
    [[nodiscard]] T* claim(WaitStrategy w, std::uint64_t deadlineNs = 0) {
        T* slot = nullptr;
        waitUntil(control().spaceFree, w, deadlineNs, [&] { return (slot = tryClaim()) != nullptr; });
        return slot;
    }
    void publish() {
        Control& c = control();
        const std::uint64_t pos = c.enqueuePos.load(std::memory_order_relaxed);
        // SYNC POINT: release pairs with the consumer's acquire of the sequence in tryTake().
        headAt(pos).sequence.store(pos + 1, std::memory_order_release);
        c.enqueuePos.store(pos + 1, std::memory_order_relaxed);
        notifyLowestSleeper(c.dataReady);  // each frame is one worker's
        warmSlot(slotAt(pos + 1), slotBytes_);
    }

    // ---- consumers -------------------------------------------------------------
    struct Taken {
        T* frame = nullptr;
        std::uint64_t position = 0;
    };
    // Takes one frame or returns {nullptr}. The frame stays valid until finish().
    [[nodiscard]] Taken tryTake() {
        Control& c = control();
        ConsumerEntry& mine = c.consumers[me_];
        std::uint64_t pos = c.dequeuePos.load(std::memory_order_relaxed);
        // Bounded: losing a race to another consumer repeats a few times at
        // most; indices scribbled on by a broken process must not hang us.
        for (int attempt = 0; attempt < 1024; ++attempt) {
            SlotHead& s = headAt(pos);
            // SYNC POINT: acquire pairs with the producer's release in publish().
            const std::uint64_t seq = s.sequence.load(std::memory_order_acquire);
            const auto diff = static_cast<std::int64_t>(seq - (pos + 1));
            if (diff < 0) {  // empty: we hold nothing, so name nothing (a store only after a lost race)
                if (mine.taking.load(std::memory_order_relaxed) != kNoPosition) mine.taking.store(kNoPosition, std::memory_order_release);
                return {};
            }
            if (diff > 0) {           // someone took pos meanwhile
                pos = c.dequeuePos.load(std::memory_order_relaxed);
                continue;
            }
            // Say which frame we are taking, and since when, before taking it,
            // so that if we die or stall holding it the producer can tell whose it was.
            mine.takenAtNs.store(monotonicNanos(), std::memory_order_relaxed);
            mine.taking.store(pos, std::memory_order_seq_cst);
            // SYNC POINT: acq_rel pairs with other consumers' CAS on dequeuePos.
            if (c.dequeuePos.compare_exchange_weak(pos, pos + 1, std::memory_order_acq_rel)) return {&frameAt(pos), pos};
            // Lost the race: pos now holds the current index; try again from there.
        }
        return {};
    }
    [[nodiscard]] Taken take(WaitStrategy w, std::uint64_t deadlineNs = 0) {
        Taken t;
        waitUntil(control().dataReady, w, deadlineNs, [&] { return (t = tryTake()).frame != nullptr; }, false, me_);
        return t;
    }
    // Gives the slot back; false if the producer took it back first (held past its deadline).
    bool finish(const Taken& t) {
        std::uint64_t expected = t.position + 1;
        // SYNC POINT: release pairs with the producer's acquire in tryClaim().
        const bool mine = headAt(t.position).sequence.compare_exchange_strong(expected, t.position + capacity_, std::memory_order_acq_rel);
        control().consumers[me_].taking.store(kNoPosition, std::memory_order_release);
        notify(control().spaceFree);
        return mine;
    }
    // True if the frame was still ours after everything read from it so far:
    // the seqlock reader's check, paired with the fence in reclaim().
    bool isStillHeld(const Taken& t) {
        // SYNC POINT: acquire fence pairs with the release fence in reclaim().
        std::atomic_thread_fence(std::memory_order_acquire);
        return headAt(t.position).sequence.load(std::memory_order_relaxed) == t.position + 1;
    }

    std::uint64_t getReclaimed() { return control().reclaimed.load(std::memory_order_relaxed); }
    Segment& updSegment() { return segment_; }

private:
    static std::uint32_t slotBytesFor(std::uint32_t frameBytes) { return sizeof(SlotHead) + roundUpToCacheLine(frameBytes); }
    static AbiFingerprint fingerprint(std::uint32_t frameBytes) { return makeFingerprint<T>(frameBytes, slotBytesFor(frameBytes), 64); }
    WorkQueue(Segment s, std::uint32_t frameBytes)
        : segment_(std::move(s)), capacity_(segment_.getHeader().geometry.capacity), mask_(capacity_ - 1),
          slotBytes_(slotBytesFor(frameBytes)) {
        checkGeometry(segment_.getName(), segment_.getHeader().geometry, sizeof(Control), slotBytes_, true);
    }
    Control& control() { return *static_cast<Control*>(segment_.updPayload()); }
    char* slotAt(std::uint64_t position) { return static_cast<char*>(segment_.updPayload()) + sizeof(Control) + (position & mask_) * slotBytes_; }
    SlotHead& headAt(std::uint64_t position) { return *reinterpret_cast<SlotHead*>(slotAt(position)); }
    T& frameAt(std::uint64_t position) { return *reinterpret_cast<T*>(slotAt(position) + sizeof(SlotHead)); }
    T* reclaim(std::uint64_t pos, std::uint64_t held) {
        Control& c = control();
        for (ConsumerEntry& e : c.consumers)
            if (e.taking.load(std::memory_order_acquire) == held) e.taking.store(kNoPosition, std::memory_order_release);
        headAt(pos).sequence.store(pos, std::memory_order_relaxed);
        // SYNC POINT: orders the sequence change before the new frame's writes;
        // a late holder's acquire fence in isStillHeld() pairs with it.
        std::atomic_thread_fence(std::memory_order_release);
        c.reclaimed.fetch_add(1, std::memory_order_relaxed);
        stuckSinceNs_ = 0;
        return &frameAt(pos);
    }
    static constexpr std::uint64_t kLivenessCheckNs = 5'000'000;
    Segment segment_;
    std::uint32_t capacity_, mask_, slotBytes_;
    std::uint64_t stuckSinceNs_ = 0, lastLivenessCheckNs_ = 0, holdDeadlineNs_ = 0;  // producer-local
    int me_ = -1;                                                // consumer: registry entry
};

}  // namespace rtmsk::shm
