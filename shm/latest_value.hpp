#pragma once
// (d) Latest-value slot: a seqlock over one frame, for readers that want the
// current state, not every frame (a feedback display). One writer; readers
// retry until they copy a frame that was not being written meanwhile, so a
// torn value is never returned. Readers may map it read-only.
#include <atomic>
#include <cstdint>
#include <new>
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
        alignas(64) T frame;
    };

    static LatestValue create(const std::string& instance, const std::string& channel, const CreateOptions& o = {}) {
        Geometry g{ChannelKind::LatestValue, 1, sizeof(Control)};
        Segment seg = Segment::create(instance, channel, g, makeFingerprint<T, Control>(), o);
        new (seg.updPayload()) Control{};
        seg.publishLayout();
        return LatestValue(std::move(seg));
    }
    static LatestValue attach(const std::string& instance, const std::string& channel, Access access = Access::ReadOnly) {
        return LatestValue(Segment::attach(instance, channel, ChannelKind::LatestValue, makeFingerprint<T, Control>(), access));
    }

    // ---- writer --------------------------------------------------------------
    T& beginWrite() {
        Control& c = control();
        c.sequence.store(c.sequence.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
        // SYNC POINT: orders the odd sequence before the frame writes; pairs with the reader's acquire fence.
        std::atomic_thread_fence(std::memory_order_release);
        return c.frame;
    }
    void endWrite() {
        Control& c = control();
        // SYNC POINT: release pairs with the reader's acquire load of the sequence.
        c.sequence.store(c.sequence.load(std::memory_order_relaxed) + 1, std::memory_order_release);
        notify(c.changed);
    }
    void write(const T& v) {
        storeWords(v, beginWrite());
        endWrite();
    }

    // ---- readers --------------------------------------------------------------
    // Copies the current value; returns its version (number of writes), 0 if never written.
    std::uint64_t read(T& out) {
        Control& c = control();
        for (;;) {
            // SYNC POINT: acquire pairs with the release in endWrite().
            const std::uint64_t before = c.sequence.load(std::memory_order_acquire);
            if (before & 1) {
                cpuRelax();
                continue;
            }
            loadWords(c.frame, out);
            // SYNC POINT: pairs with the writer's release fence in beginWrite().
            std::atomic_thread_fence(std::memory_order_acquire);
            if (c.sequence.load(std::memory_order_relaxed) == before) return before / 2;
        }
    }
    // Waits for a version newer than `seen`.
    std::uint64_t readNewer(T& out, std::uint64_t seen, WaitStrategy w, std::uint64_t deadlineNs = 0) {
        Control& c = control();
        waitUntil(c.changed, w, deadlineNs, [&] { return c.sequence.load(std::memory_order_acquire) / 2 > seen; }, segment_.isReadOnly());
        return read(out);
    }
    Segment& updSegment() { return segment_; }

private:
    explicit LatestValue(Segment s) : segment_(std::move(s)) {}
    Control& control() { return *static_cast<Control*>(const_cast<void*>(segment_.getPayload())); }
    Segment segment_;
};

}  // namespace rtmsk::shm
