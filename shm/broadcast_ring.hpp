#pragma once
// (b) Broadcast ring: one writer that never waits, any number of readers, each
// with its own cursor in its own memory (so readers can map the segment
// read-only). Each slot carries a sequence number (a per-slot seqlock): odd
// while the writer fills it, 2*position+2 once published. A reader that falls
// a whole ring behind has been lapped: it skips to the oldest frame still
// there and counts what it lost. A torn frame is never returned. Frames are T,
// or T followed by arrays whose size is fixed when the ring is created.
//
// Readers that map the ring read-only cannot announce in its control block
// that they sleep, so the ring has a companion segment,
// "<channel>-asleep", one word its readers map read-write and count
// themselves in while they sleep; the writer wakes them when it is non-zero.
// It holds nothing else: a reader that scribbles on it costs the writer at
// worst a futex wake per frame, or itself its prompt wake-up (it then polls
// in 2 ms slices, as a reader does when the companion cannot be mapped).
#include <atomic>
#include <cstdint>
#include <new>
#include <memory>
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
    // A slot: its sequence on a cache line of its own, then the frame.
    struct alignas(64) SlotHead {
        std::atomic<std::uint64_t> sequence{0};
    };
    struct Control {
        alignas(64) std::atomic<std::uint64_t> head{0};  // positions published so far
        WakeBlock dataReady;
    };
    // The companion segment's one word: read-only readers asleep on dataReady.
    struct alignas(64) ReadersAsleep {
        std::atomic<std::uint32_t> count{0};
    };
    static std::string getAsleepChannel(const std::string& channel) { return channel + "-asleep"; }

    static BroadcastRing create(const std::string& instance, const std::string& channel, std::uint32_t capacity,
                                std::uint32_t frameBytes = sizeof(T), const CreateOptions& o = {}) {
        if (capacity < 2 || (capacity & (capacity - 1))) throw std::invalid_argument("ring capacity must be a power of two >= 2");
        const std::uint32_t slot = slotBytesFor(checkFrameBytes<T>(frameBytes));
        Geometry g{ChannelKind::Broadcast, capacity, sizeof(Control) + std::uint64_t{capacity} * slot};
        Segment seg = Segment::create(instance, channel, g, fingerprint(frameBytes), o);
        new (seg.updPayload()) Control{};
        BroadcastRing r(std::move(seg), frameBytes);
        for (std::uint32_t i = 0; i < capacity; ++i) new (&r.headAt(i)) SlotHead{};
        Segment asleep = Segment::create(instance, getAsleepChannel(channel), Geometry{ChannelKind::ReadersAsleep, 1, sizeof(ReadersAsleep)},
                                         asleepFingerprint(), o);
        new (asleep.updPayload()) ReadersAsleep{};
        asleep.publishLayout();
        r.useAsleep(std::move(asleep));
        r.segment_.publishLayout();
        return r;
    }
    // The writer of a ring someone else created (e.g. the supervisor): it
    // continues from the published head.
    static BroadcastRing attachWriter(const std::string& instance, const std::string& channel, std::uint32_t frameBytes = sizeof(T)) {
        BroadcastRing r(Segment::attach(instance, channel, ChannelKind::Broadcast, fingerprint(frameBytes), Access::ReadWrite), frameBytes);
        r.writePos_ = r.control().head.load(std::memory_order_acquire);
        r.useAsleep(Segment::attach(instance, getAsleepChannel(channel), ChannelKind::ReadersAsleep, asleepFingerprint(), Access::ReadWrite));
        return r;
    }
    static BroadcastRing attachReader(const std::string& instance, const std::string& channel, Access access = Access::ReadOnly,
                                      std::uint32_t frameBytes = sizeof(T)) {
        BroadcastRing r(Segment::attach(instance, channel, ChannelKind::Broadcast, fingerprint(frameBytes), access), frameBytes);
        r.cursor_ = r.control().head.load(std::memory_order_acquire);  // start at the newest frame
        if (access == Access::ReadOnly) try {
                r.useAsleep(Segment::attach(instance, getAsleepChannel(channel), ChannelKind::ReadersAsleep, asleepFingerprint(), Access::ReadWrite));
            } catch (const std::exception&) {
                // No companion (removed, or not this user's to write): woken by polling instead.
            }
        return r;
    }
    // The creator's companion goes with it; the ring's own name its creator's owner removes (Segment::unlink).
    ~BroadcastRing() {
        if (asleep_ && asleep_->isCreator()) asleep_->unlink();
    }
    BroadcastRing(BroadcastRing&&) noexcept = default;
    BroadcastRing& operator=(BroadcastRing&&) noexcept = default;

    // ---- writer (never waits) -------------------------------------------------
    T& claim() {
        SlotHead& s = headAt(writePos_);
        s.sequence.store(2 * writePos_ + 1, std::memory_order_relaxed);
        // SYNC POINT: this fence orders the odd sequence before the frame writes;
        // readers pair it with their acquire fence before re-reading the sequence.
        std::atomic_thread_fence(std::memory_order_release);
        return frameAt(writePos_);
    }
    void publish() {
        SlotHead& s = headAt(writePos_);
        // SYNC POINT: release pairs with the reader's acquire load of the sequence.
        s.sequence.store(2 * writePos_ + 2, std::memory_order_release);
        ++writePos_;
        // SYNC POINT: release pairs with the reader's acquire load of head.
        control().head.store(writePos_, std::memory_order_release);
        notify(control().dataReady, readersAsleep_);
        warmSlot(slotAt(writePos_), slotBytes_);
    }
    // Writer: another process wrote since this one last did (the writer's
    // job moved between processes, baton.hpp): continue from the published head.
    void continueAfterOtherWriter() {
        // SYNC POINT: acquire pairs with the other writer's release store of head in publish().
        writePos_ = control().head.load(std::memory_order_acquire);
    }
    // Writer: the frame it published last (nullptr before the first); a
    // restarted writer learns from it where its predecessor stopped.
    const T* getLastPublished() { return writePos_ ? &frameAt(writePos_ - 1) : nullptr; }
    // Copying form of claim/publish (word-atomic, for sanitizer-clean tests).
    // frame: getFrameBytes() bytes.
    void write(const T& frame) {
        storeWords(&frame, &claim(), frameBytes_);
        publish();
    }

    // ---- reader --------------------------------------------------------------
    // Copies the next frame into out. Lapping is handled inside: lost frames
    // are added to getLost() and reading continues at the oldest valid frame.
    // out: getFrameBytes() bytes.
    [[nodiscard]] ReadStatus tryRead(T& out) {
        // Bounded: an honest writer laps a reader a few times at most; a ring
        // scribbled on by a broken process must not hang its readers.
        for (int attempt = 0; attempt < kMaxRetries; ++attempt) {
            // SYNC POINT: acquire pairs with the writer's release store of head.
            const std::uint64_t head = control().head.load(std::memory_order_acquire);
            if (cursor_ == head) return ReadStatus::Empty;
            if (head - cursor_ > capacity_ - 1) skipTo(head - (capacity_ - 1));
            SlotHead& s = headAt(cursor_);
            // SYNC POINT: acquire pairs with the writer's release store of the sequence in publish().
            const std::uint64_t before = s.sequence.load(std::memory_order_acquire);
            if (before != 2 * cursor_ + 2) {
                if (before > 2 * cursor_ + 2) continue;  // overwritten already: lapped, head has moved on
                return ReadStatus::Empty;                // being written: not ours yet
            }
            loadWords(&frameAt(cursor_), &out, frameBytes_);
            // SYNC POINT: pairs with the writer's release fence in claim().
            std::atomic_thread_fence(std::memory_order_acquire);
            if (s.sequence.load(std::memory_order_relaxed) != before) continue;  // torn: the writer lapped us mid-copy
            ++cursor_;
            return ReadStatus::Ok;
        }
        return ReadStatus::Empty;
    }
    [[nodiscard]] bool read(T& out, WaitStrategy w, std::uint64_t deadlineNs = 0) {
        bool got = false;
        waitForData(w, deadlineNs, [&] { return got = tryRead(out) == ReadStatus::Ok; });
        return got;
    }
    // Reader: waits until ready() (tryRead or tryPeek found a frame) or the deadline, as read() does.
    template <class Ready>
    bool waitForData(WaitStrategy w, std::uint64_t deadlineNs, Ready ready) {
        return waitUntil(control().dataReady, w, deadlineNs, ready, segment_.isReadOnly(), -1, segment_.isReadOnly() ? readersAsleep_ : nullptr);
    }
    // Zero-copy form of tryRead: the next frame in place, and its position.
    // The writer reuses the slot one ring later, so whoever keeps the pointer
    // checks isIntact(position) after using what it read (a seqlock read
    // spread over the caller's own code).
    [[nodiscard]] const T* tryPeek(std::uint64_t& position) {
        // Bounded: an honest writer laps a reader a few times at most; a ring
        // scribbled on by a broken process must not hang its readers.
        for (int attempt = 0; attempt < kMaxRetries; ++attempt) {
            // SYNC POINT: acquire pairs with the writer's release store of head.
            const std::uint64_t head = control().head.load(std::memory_order_acquire);
            if (cursor_ == head) return nullptr;
            if (head - cursor_ > capacity_ - 1) skipTo(head - (capacity_ - 1));
            SlotHead& s = headAt(cursor_);
            // SYNC POINT: acquire pairs with the writer's release store of the sequence in publish().
            const std::uint64_t seq = s.sequence.load(std::memory_order_acquire);
            if (seq != 2 * cursor_ + 2) {
                if (seq > 2 * cursor_ + 2) continue;
                return nullptr;
            }
            position = cursor_++;
            return &frameAt(position);
        }
        return nullptr;
    }
    bool isIntact(std::uint64_t position) {
        // SYNC POINT: pairs with the writer's release fence in claim(), as in tryRead.
        std::atomic_thread_fence(std::memory_order_acquire);
        return headAt(position).sequence.load(std::memory_order_relaxed) == 2 * position + 2;
    }
    // Drops everything older than the newest frame without counting it lost:
    // for readers that want the current state rather than every frame.
    void skipToNewest() {
        const std::uint64_t head = control().head.load(std::memory_order_acquire);
        if (head > cursor_ + 1) cursor_ = head - 1;
    }
    WakeBlock& updDataReady() { return control().dataReady; }
    // A read-only reader wakes as soon as a frame is published (else within 2 ms: the companion could not be mapped).
    bool isWokenPromptly() const { return readersAsleep_ != nullptr; }
    std::uint64_t getLost() const { return lost_; }
    std::uint32_t getFrameBytes() const { return frameBytes_; }
    std::uint64_t getCursor() const { return cursor_; }
    Segment& updSegment() { return segment_; }

private:
    static constexpr int kMaxRetries = 64;
    static std::uint32_t slotBytesFor(std::uint32_t frameBytes) { return sizeof(SlotHead) + roundUpToCacheLine(frameBytes); }
    static AbiFingerprint fingerprint(std::uint32_t frameBytes) { return makeFingerprint<T>(frameBytes, slotBytesFor(frameBytes), 64); }
    static AbiFingerprint asleepFingerprint() { return makeFingerprint<ReadersAsleep>(sizeof(ReadersAsleep), sizeof(ReadersAsleep), 64); }
    void useAsleep(Segment s) {
        checkGeometry(s.getName(), s.getHeader().geometry, sizeof(ReadersAsleep), 0, false);
        asleep_ = std::make_unique<Segment>(std::move(s));
        readersAsleep_ = &static_cast<ReadersAsleep*>(asleep_->updPayload())->count;
    }
    BroadcastRing(Segment s, std::uint32_t frameBytes)
        : segment_(std::move(s)), capacity_(segment_.getHeader().geometry.capacity), mask_(capacity_ - 1), frameBytes_(frameBytes),
          slotBytes_(slotBytesFor(frameBytes)) {
        checkGeometry(segment_.getName(), segment_.getHeader().geometry, sizeof(Control), slotBytes_, true);
    }
    void skipTo(std::uint64_t pos) {
        lost_ += pos - cursor_;
        cursor_ = pos;
    }
    Control& control() { return *static_cast<Control*>(const_cast<void*>(segment_.getPayload())); }
    char* slotAt(std::uint64_t position) {
        return static_cast<char*>(const_cast<void*>(segment_.getPayload())) + sizeof(Control) + (position & mask_) * slotBytes_;
    }
    SlotHead& headAt(std::uint64_t position) { return *reinterpret_cast<SlotHead*>(slotAt(position)); }
    T& frameAt(std::uint64_t position) { return *reinterpret_cast<T*>(slotAt(position) + sizeof(SlotHead)); }
    Segment segment_;
    std::unique_ptr<Segment> asleep_;                       // the companion (none: a reader that polls; moved: the new owner's)
    std::atomic<std::uint32_t>* readersAsleep_ = nullptr;  // its word, in its mapping
    std::uint32_t capacity_, mask_, frameBytes_, slotBytes_;
    std::uint64_t writePos_ = 0, cursor_ = 0, lost_ = 0;
};

}  // namespace rtmsk::shm
