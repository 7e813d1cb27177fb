#pragma once
// (a) Single-producer single-consumer ring in shared memory. Zero-copy: the
// writer claims a slot, fills it in place and publishes it; the reader reads
// it in place and releases it. A frame is delivered once the writer published
// it, never before, so a writer killed mid-write leaves nothing half-made
// behind: the unpublished slot is simply never seen. Frames are T, or T
// followed by arrays whose size is fixed when the ring is created (frameBytes).
#include <atomic>
#include <cstdint>
#include <new>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <unistd.h>

#include "segment.hpp"
#include "wait.hpp"

namespace rtmsk::shm {

template <class T>
class SpscRing {
    static_assert(std::is_trivially_copyable_v<T>, "frames must be trivially copyable");

public:
    struct Control {
        alignas(64) std::atomic<std::uint64_t> head{0};  // next position to publish (writer)
        alignas(64) std::atomic<std::uint64_t> tail{0};  // next position to read (reader)
        WakeBlock dataReady, spaceFree;
        alignas(64) std::atomic<std::uint64_t> readerHeartbeatNs{0};
        std::atomic<std::int32_t> readerPid{0};
    };

    static SpscRing create(const std::string& instance, const std::string& channel, std::uint32_t capacity,
                           std::uint32_t frameBytes = sizeof(T), const CreateOptions& o = {}) {
        if (capacity == 0 || (capacity & (capacity - 1))) throw std::invalid_argument("ring capacity must be a power of two");
        const std::uint32_t slot = roundUpToCacheLine(checkFrameBytes<T>(frameBytes));
        Geometry g{ChannelKind::Spsc, capacity, sizeof(Control) + std::uint64_t{capacity} * slot};
        Segment seg = Segment::create(instance, channel, g, fingerprint(frameBytes), o);
        new (seg.updPayload()) Control{};
        seg.publishLayout();
        return SpscRing(std::move(seg), slot);
    }
    // The reader maps it read-write: it owns the tail.
    static SpscRing attach(const std::string& instance, const std::string& channel, std::uint32_t frameBytes = sizeof(T)) {
        SpscRing r(Segment::attach(instance, channel, ChannelKind::Spsc, fingerprint(frameBytes), Access::ReadWrite),
                   roundUpToCacheLine(frameBytes));
        r.control().readerPid.store(getpid(), std::memory_order_relaxed);
        return r;
    }

    // ---- writer --------------------------------------------------------------
    [[nodiscard]] T* tryClaim() {
        Control& c = control();
        const std::uint64_t head = c.head.load(std::memory_order_relaxed);
        // The reader's tail as last seen (rigtorp's cached index): the shared
        // cache line is read only when the ring looks full by it, not on every claim.
        if (head - seenTail_ >= capacity_) {
            // SYNC POINT: acquire pairs with the reader's release of tail in release().
            seenTail_ = c.tail.load(std::memory_order_acquire);
            if (head - seenTail_ >= capacity_) return nullptr;
        }
        return slotAt(head);
    }
    [[nodiscard]] T* claim(WaitStrategy w, std::uint64_t deadlineNs = 0) {
        T* slot = nullptr;
        waitUntil(control().spaceFree, w, deadlineNs, [&] { return (slot = tryClaim()) != nullptr; });
        return slot;
    }
    void publish() {
        Control& c = control();
        // SYNC POINT: release pairs with the reader's acquire of head in tryPeek().
        c.head.store(c.head.load(std::memory_order_relaxed) + 1, std::memory_order_release);
        notify(c.dataReady);
    }

    // ---- reader --------------------------------------------------------------
    [[nodiscard]] const T* tryPeek() {
        Control& c = control();
        const std::uint64_t tail = c.tail.load(std::memory_order_relaxed);
        // The writer's head as last seen: frames below it were published (the
        // acquire that read it made them visible), so only an empty-looking ring reloads it.
        if (seenHead_ <= tail) {  // "<": a restarted reader's view starts at 0, below its tail
            // SYNC POINT: acquire pairs with the writer's release of head in publish().
            seenHead_ = c.head.load(std::memory_order_acquire);
            if (seenHead_ <= tail) return nullptr;
        }
        return slotAt(tail);
    }
    [[nodiscard]] const T* peek(WaitStrategy w, std::uint64_t deadlineNs = 0) {
        const T* f = nullptr;
        waitUntil(control().dataReady, w, deadlineNs, [&] { return (f = tryPeek()) != nullptr; });
        return f;
    }
    void release() {
        Control& c = control();
        // SYNC POINT: release pairs with the writer's acquire of tail in tryClaim().
        c.tail.store(c.tail.load(std::memory_order_relaxed) + 1, std::memory_order_release);
        notify(c.spaceFree);
    }
    void readerBeat() { control().readerHeartbeatNs.store(monotonicNanos(), std::memory_order_relaxed); }

    // Writer: the frame it published last (nullptr before the first), which
    // stays in its slot until the writer claims that slot again: how a
    // restarted writer learns where its predecessor stopped.
    const T* getLastPublished() {
        const std::uint64_t head = control().head.load(std::memory_order_relaxed);
        return head ? slotAt(head - 1) : nullptr;
    }
    std::uint64_t getFill() { return control().head.load(std::memory_order_acquire) - control().tail.load(std::memory_order_acquire); }
    std::uint32_t getCapacity() const { return capacity_; }
    Segment& updSegment() { return segment_; }

private:
    static AbiFingerprint fingerprint(std::uint32_t frameBytes) { return makeFingerprint<T>(frameBytes, roundUpToCacheLine(frameBytes), 64); }
    SpscRing(Segment s, std::uint32_t slotBytes)
        : segment_(std::move(s)), capacity_(segment_.getHeader().geometry.capacity), mask_(capacity_ - 1), slotBytes_(slotBytes) {
        checkGeometry(segment_.getName(), segment_.getHeader().geometry, sizeof(Control), slotBytes_, true);
    }
    Control& control() { return *static_cast<Control*>(segment_.updPayload()); }
    T* slotAt(std::uint64_t position) {
        return reinterpret_cast<T*>(static_cast<char*>(segment_.updPayload()) + sizeof(Control) + (position & mask_) * slotBytes_);
    }
    Segment segment_;
    std::uint32_t capacity_, mask_, slotBytes_;
    // This process's view of the other side's index (never in shared memory):
    // the writer's of tail, the reader's of head. Stale only towards "full" or
    // "empty", which a reload corrects; a restarted process starts from 0,
    // which reads as full or empty, and reloads.
    std::uint64_t seenTail_ = 0, seenHead_ = 0;
};

}  // namespace rtmsk::shm
