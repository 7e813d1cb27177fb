#pragma once
// (b) Broadcast ring: one writer that never waits, any number of readers, each
// with its own cursor in its own memory (so readers can map the segment
// read-only). Each slot carries a sequence number (a per-slot seqlock): odd
// while the writer fills it, 2*position+2 once published. A reader that falls
// a whole ring behind has been lapped: it skips to the oldest frame still
// there and counts what it lost. A torn frame is never returned.
#include <atomic>
#include <cstdint>
#include <new>
#include <stdexcept>
#include <string>

#include "frame_copy.hpp"
#include "segment.hpp"
#include "wait.hpp"

namespace rtmsk::shm {

enum class ReadStatus { Ok, Empty };

template <class T>
class BroadcastRing {
public:
    struct alignas(64) Slot {
        std::atomic<std::uint64_t> sequence{0};
        T frame;
    };
    struct Control {
        alignas(64) std::atomic<std::uint64_t> head{0};  // positions published so far
        WakeBlock dataReady;
    };

    static BroadcastRing create(const std::string& instance, const std::string& channel, std::uint32_t capacity, const CreateOptions& o = {}) {
        if (capacity < 2 || (capacity & (capacity - 1))) throw std::invalid_argument("ring capacity must be a power of two >= 2");
        Geometry g{ChannelKind::Broadcast, capacity, sizeof(Control) + std::uint64_t{capacity} * sizeof(Slot)};
        Segment seg = Segment::create(instance, channel, g, makeFingerprint<T, Slot>(), o);
        new (seg.updPayload()) Control{};
        auto* s = reinterpret_cast<Slot*>(static_cast<char*>(seg.updPayload()) + sizeof(Control));
        for (std::uint32_t i = 0; i < capacity; ++i) new (&s[i]) Slot{};
        seg.publishLayout();
        return BroadcastRing(std::move(seg), true);
    }
    // The writer of a ring someone else created (e.g. the supervisor): it
    // continues from the published head.
    static BroadcastRing attachWriter(const std::string& instance, const std::string& channel) {
        BroadcastRing r(Segment::attach(instance, channel, ChannelKind::Broadcast, makeFingerprint<T, Slot>(), Access::ReadWrite), true);
        r.writePos_ = r.control().head.load(std::memory_order_acquire);
        return r;
    }
    static BroadcastRing attachReader(const std::string& instance, const std::string& channel, Access access = Access::ReadOnly) {
        BroadcastRing r(Segment::attach(instance, channel, ChannelKind::Broadcast, makeFingerprint<T, Slot>(), access), false);
        r.cursor_ = r.control().head.load(std::memory_order_acquire);  // start at the newest frame
        return r;
    }

    // ---- writer (never waits) -------------------------------------------------
    T& claim() {
        Slot& s = slots()[writePos_ & mask_];
        s.sequence.store(2 * writePos_ + 1, std::memory_order_relaxed);
        // SYNC POINT: this fence orders the odd sequence before the frame writes;
        // readers pair it with their acquire fence before re-reading the sequence.
        std::atomic_thread_fence(std::memory_order_release);
        return s.frame;
    }
    void publish() {
        Slot& s = slots()[writePos_ & mask_];
        // SYNC POINT: release pairs with the reader's acquire load of the sequence.
        s.sequence.store(2 * writePos_ + 2, std::memory_order_release);
        ++writePos_;
        // SYNC POINT: release pairs with the reader's acquire load of head.
        control().head.store(writePos_, std::memory_order_release);
        notify(control().dataReady);
    }
    // Copying form of claim/publish (word-atomic, for sanitizer-clean tests).
    void write(const T& frame) {
        storeWords(frame, claim());
        publish();
    }

    // ---- reader --------------------------------------------------------------
    // Copies the next frame into out. Lapping is handled inside: lost frames
    // are added to getLost() and reading continues at the oldest valid frame.
    ReadStatus tryRead(T& out) {
        for (;;) {
            // SYNC POINT: acquire pairs with the writer's release store of head.
            const std::uint64_t head = control().head.load(std::memory_order_acquire);
            if (cursor_ == head) return ReadStatus::Empty;
            if (head - cursor_ > capacity_ - 1) skipTo(head - (capacity_ - 1));
            Slot& s = slots()[cursor_ & mask_];
            // SYNC POINT: acquire pairs with the writer's release store of the sequence in publish().
            const std::uint64_t before = s.sequence.load(std::memory_order_acquire);
            if (before != 2 * cursor_ + 2) {
                if (before > 2 * cursor_ + 2) continue;  // overwritten already: lapped, head has moved on
                return ReadStatus::Empty;                // being written: not ours yet
            }
            loadWords(s.frame, out);
            // SYNC POINT: pairs with the writer's release fence in claim().
            std::atomic_thread_fence(std::memory_order_acquire);
            if (s.sequence.load(std::memory_order_relaxed) != before) continue;  // torn: the writer lapped us mid-copy
            ++cursor_;
            return ReadStatus::Ok;
        }
    }
    bool read(T& out, WaitStrategy w, std::uint64_t deadlineNs = 0) {
        bool got = false;
        waitUntil(control().dataReady, w, deadlineNs, [&] { return got = tryRead(out) == ReadStatus::Ok; }, segment_.isReadOnly());
        return got;
    }
    // Zero-copy form of tryRead: the next frame in place, and its position.
    // The writer reuses the slot one ring later, so whoever keeps the pointer
    // checks isIntact(position) after using what it read (a seqlock read
    // spread over the caller's own code).
    const T* tryPeek(std::uint64_t& position) {
        for (;;) {
            // SYNC POINT: acquire pairs with the writer's release store of head.
            const std::uint64_t head = control().head.load(std::memory_order_acquire);
            if (cursor_ == head) return nullptr;
            if (head - cursor_ > capacity_ - 1) skipTo(head - (capacity_ - 1));
            Slot& s = slots()[cursor_ & mask_];
            // SYNC POINT: acquire pairs with the writer's release store of the sequence in publish().
            const std::uint64_t seq = s.sequence.load(std::memory_order_acquire);
            if (seq != 2 * cursor_ + 2) {
                if (seq > 2 * cursor_ + 2) continue;
                return nullptr;
            }
            position = cursor_++;
            return &s.frame;
        }
    }
    bool isIntact(std::uint64_t position) {
        // SYNC POINT: pairs with the writer's release fence in claim(), as in tryRead.
        std::atomic_thread_fence(std::memory_order_acquire);
        return slots()[position & mask_].sequence.load(std::memory_order_relaxed) == 2 * position + 2;
    }
    // Drops everything older than the newest frame without counting it lost:
    // for readers that want the current state rather than every frame.
    void skipToNewest() {
        const std::uint64_t head = control().head.load(std::memory_order_acquire);
        if (head > cursor_ + 1) cursor_ = head - 1;
    }
    WakeBlock& updDataReady() { return control().dataReady; }
    std::uint64_t getLost() const { return lost_; }
    std::uint64_t getCursor() const { return cursor_; }
    Segment& updSegment() { return segment_; }

private:
    BroadcastRing(Segment s, bool writer)
        : segment_(std::move(s)), capacity_(segment_.getHeader().geometry.capacity), mask_(capacity_ - 1) {
        if (writer) writePos_ = 0;
    }
    void skipTo(std::uint64_t pos) {
        lost_ += pos - cursor_;
        cursor_ = pos;
    }
    Control& control() { return *static_cast<Control*>(const_cast<void*>(segment_.getPayload())); }
    Slot* slots() { return reinterpret_cast<Slot*>(static_cast<char*>(const_cast<void*>(segment_.getPayload())) + sizeof(Control)); }
    Segment segment_;
    std::uint32_t capacity_, mask_;
    std::uint64_t writePos_ = 0, cursor_ = 0, lost_ = 0;
};

}  // namespace rtmsk::shm
