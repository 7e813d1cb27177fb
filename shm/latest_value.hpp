#pragma once
// (d) Latest-value slot: a seqlock over one frame, for readers that want the
// current state, not every frame (a feedback display). One writer; readers
// retry until they copy a frame that was not being written meanwhile, so a
// torn value is never returned. Readers may map it read-only. The value is T,
// or T followed by arrays whose size is fixed when the slot is created.
#include <atomic>
#include <cstdint>
#include <new>
#include <stdexcept>
#include <string>

#include "frame_copy.hpp"
#include "segment.hpp"
#include "wait.hpp"

namespace rtmsk::shm {

template <class T>
class LatestValue {
public:
    struct Control {
        alignas(64) std::atomic<std::uint64_t> sequence{0};  // odd while writing; 2n after n writes
        WakeBlock changed;
    };  // the value follows

    static LatestValue create(const std::string& instance, const std::string& channel, std::uint32_t frameBytes = sizeof(T),
                              const CreateOptions& o = {}) {
        Geometry g{ChannelKind::LatestValue, 1, sizeof(Control) + roundUpToCacheLine(checkFrameBytes<T>(frameBytes))};
        Segment seg = Segment::create(instance, channel, g, fingerprint(frameBytes), o);
        new (seg.updPayload()) Control{};
        seg.publishLayout();
        return LatestValue(std::move(seg), frameBytes);
    }
    static LatestValue attach(const std::string& instance, const std::string& channel, Access access = Access::ReadOnly,
                              std::uint32_t frameBytes = sizeof(T)) {
        return LatestValue(Segment::attach(instance, channel, ChannelKind::LatestValue, fingerprint(frameBytes), access), frameBytes);
    }
    // A value whose size only the segment knows (a reader learning the layout): attach first, then read getFrameBytes().
    static LatestValue attachAnySize(const std::string& instance, const std::string& channel, Access access = Access::ReadOnly) {
        Segment seg = Segment::attachUnchecked(instance, channel, ChannelKind::LatestValue, access);
        const std::uint32_t bytes = seg.getHeader().abi.frameSize;
        if (!(seg.getHeader().abi == fingerprint(bytes)))
            throw std::runtime_error("shared memory " + seg.getName() + " holds " + seg.getHeader().abi.describe() + ", expected " +
                                     fingerprint(bytes).describe());
        return LatestValue(std::move(seg), bytes);
    }

    // ---- writer --------------------------------------------------------------
    T& beginWrite() {
        Control& c = control();
        c.sequence.store(c.sequence.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
        // SYNC POINT: orders the odd sequence before the frame writes; pairs with the reader's acquire fence.
        std::atomic_thread_fence(std::memory_order_release);
        return value();
    }
    void endWrite() {
        Control& c = control();
        // SYNC POINT: release pairs with the reader's acquire load of the sequence.
        c.sequence.store(c.sequence.load(std::memory_order_relaxed) + 1, std::memory_order_release);
        notify(c.changed);
    }
    // v: getFrameBytes() bytes.
    void write(const T& v) {
        storeWords(&v, &beginWrite(), frameBytes_);
        endWrite();
    }

    // ---- readers --------------------------------------------------------------
    // Copies the current value (getFrameBytes() bytes) into out; returns its
    // version (number of writes), 0 if never written.
    std::uint64_t read(T& out) {
        Control& c = control();
        // Bounded: a write takes nanoseconds, so a sequence that stays odd this
        // long is a dead or scribbling writer, and its readers must not hang.
        for (long attempt = 0; attempt < kMaxRetries; ++attempt) {
            // SYNC POINT: acquire pairs with the release in endWrite().
            const std::uint64_t before = c.sequence.load(std::memory_order_acquire);
            if (before & 1) {
                cpuRelax();
                continue;
            }
            loadWords(&value(), &out, frameBytes_);
            // SYNC POINT: pairs with the writer's release fence in beginWrite().
            std::atomic_thread_fence(std::memory_order_acquire);
            if (c.sequence.load(std::memory_order_relaxed) == before) return before / 2;
        }
        throw std::runtime_error("shared memory " + segment_.getName() + ": its writer never finishes a write (died mid-write, or the segment is damaged)");
    }
    // Waits for a version newer than `seen`.
    std::uint64_t readNewer(T& out, std::uint64_t seen, WaitStrategy w, std::uint64_t deadlineNs = 0) {
        Control& c = control();
        waitUntil(c.changed, w, deadlineNs, [&] { return c.sequence.load(std::memory_order_acquire) / 2 > seen; }, segment_.isReadOnly());
        return read(out);
    }
    // ---- as a doorbell ----------------------------------------------------------
    // Several processes may ring (each after publishing on a channel of its
    // own); the one waiter sleeps on one futex for all of them instead of
    // polling each channel. No value is written.
    void ring() { notify(control().changed); }
    // Until ready() or the deadline (monotonic ns); woken by ring() or a write.
    template <class Ready>
    bool waitForRing(WaitStrategy w, std::uint64_t deadlineNs, Ready ready) {
        return waitUntil(control().changed, w, deadlineNs, ready, segment_.isReadOnly());
    }

    Segment& updSegment() { return segment_; }
    std::uint32_t getFrameBytes() const { return frameBytes_; }

private:
    static constexpr long kMaxRetries = 10'000'000;
    static AbiFingerprint fingerprint(std::uint32_t frameBytes) {
        return makeFingerprint<T>(frameBytes, sizeof(Control) + roundUpToCacheLine(frameBytes), alignof(Control));
    }
    LatestValue(Segment s, std::uint32_t frameBytes) : segment_(std::move(s)), frameBytes_(frameBytes) {}
    Control& control() { return *static_cast<Control*>(const_cast<void*>(segment_.getPayload())); }
    T& value() { return *reinterpret_cast<T*>(reinterpret_cast<char*>(&control()) + sizeof(Control)); }
    Segment segment_;
    std::uint32_t frameBytes_;
};

}  // namespace rtmsk::shm
