// sequencer: merges the IK workers' rings back into acquisition order. A
// frame still missing after sequencer.wait_ms while a later one is ready is
// declared lost and counted, never silently skipped.
// Restarted after a crash: the replacement resumes after the last frame in
// its output or the last it declared lost, whichever is later (a loss is
// published at once, with the sequence to resume from), and finds the
// workers' end-of-stream frames where they were: it leaves them in the rings.
#include <algorithm>
#include <cstring>
#include <vector>

#include "pipeline/registry.hpp"
#include "shm/latest_value.hpp"
#include "shm/spsc_ring.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

namespace {

class Sequencer final : public Stage {
public:
    explicit Sequencer(const StageContext& ctx)
        : c_(ctx.config),
          stop_(ctx.stopRequested),
          fedInProcess_(ctx.fedInProcess),
          layout_(makeChannelLayout(channel::kSequenced, ctx.plan.counts)),
          stats_(c_, "sequencer", -1, !ctx.handedOver),
          waitNs_(static_cast<std::uint64_t>(c_.sequencer.waitMs * 1e6)),
          ended_(static_cast<std::size_t>(c_.ik.workers), 0) {
        const std::uint32_t inBytes = makeChannelLayout(channel::kIk, ctx.plan.counts).frameBytes;
        for (int w = 0; w < c_.ik.workers; ++w) in_.push_back(SpscRing<FrameHeader>::attach(c_.instance, getChannelName(channel::kIk, w), inBytes));
        out_.emplace(SpscRing<FrameHeader>::attach(c_.instance, channel::kSequenced, layout_.frameBytes));
        doorbell_.emplace(LatestValue<std::uint64_t>::attach(c_.instance, channel::kIkDoorbell, Access::ReadWrite));
        if (ctx.handedOver) return;  // takeOver() resumes
        if (out_->getLastPublished()) resume();
    }

    // Handed over: where to resume is in the output and the counters (as
    // after a restart), the workers' end frames are found again in their
    // rings; only the wait for a missing frame travels.
    std::size_t getHandoverBytes() const override { return sizeof(std::uint64_t); }
    void takeOver(const std::byte* state, bool) override {
        stats_.takeOver();
        resume();
        std::fill(ended_.begin(), ended_.end(), 0);
        endedCount_ = 0;
        endSequence_ = 0;
        missingSince_ = 0;
        if (state) std::memcpy(&missingSince_, state, sizeof missingSince_);
    }
    void handOver(std::byte* state) override {
        std::memcpy(state, &missingSince_, sizeof missingSince_);
        stats_.publish();
    }
    bool hasInput() override {
        for (std::size_t w = 0; w < in_.size(); ++w)
            if (const FrameHeader* f = in_[w].tryPeek(); f && ((f->flags & kEndOfStream) ? !ended_[w] : f->sequence <= next_)) return true;
        return missingSince_ && monotonicNanos() - missingSince_ > waitNs_;
    }

    Step step() override {
        if (endedCount_ == c_.ik.workers) {
            // Frames queued but never delivered (their worker died at the end): lost.
            if (endSequence_ > next_) stats_.upd().lost += endSequence_ - next_, next_ = endSequence_;
            FrameHeader end{};
            end.flags = kEndOfStream;
            end.sequence = next_;
            forward(end);
            stats_.finish();
            return Step::Ended;
        }
        bool progressed = false, anyMayHoldNext = false;
        for (std::size_t w = 0; w < in_.size(); ++w) {
            const FrameHeader* f = in_[w].tryPeek();
            if (!f) {
                if (!ended_[w]) anyMayHoldNext = true;
                continue;
            }
            if (f->flags & kEndOfStream) {  // the worker's last frame: left in its ring (see the top)
                if (!ended_[w]) {
                    ended_[w] = 1, ++endedCount_;
                    endSequence_ = std::max(endSequence_, f->sequence);
                    progressed = true;
                }
            } else if (f->sequence < next_) {  // already declared lost: too late
                in_[w].release();
                ++stats_.upd().framesIn;
                progressed = true;
            } else if (f->sequence == next_) {
                ++stats_.upd().framesIn;
                forward(*f);
                in_[w].release();
                stats_.upd().resumeSequence = ++next_;
                missingSince_ = 0;
                progressed = true;
            }
            // f->sequence > next_: this worker cannot deliver next_ any more.
        }
        if (progressed) return Step::Progress;
        // next_ is missing. If some worker may still deliver it, wait (bounded).
        bool anyAhead = false;
        for (auto& r : in_)
            if (const FrameHeader* f = r.tryPeek(); f && !(f->flags & kEndOfStream) && f->sequence > next_) anyAhead = true;
        if (anyAhead) {
            const std::uint64_t now = monotonicNanos();
            if (!missingSince_) missingSince_ = now;
            if (!anyMayHoldNext || now - missingSince_ > waitNs_ || stop_.load()) {
                ++stats_.upd().lost;
                stats_.upd().resumeSequence = ++next_;
                missingSince_ = 0;
                stats_.publish();  // at once: a replacement must not declare it lost again
                return Step::Progress;
            }
        }
        stats_.publishIfDue();
        if (fedInProcess_) return Step::Idle;  // its one worker runs in this process: nothing can arrive while it waits
        // Every worker rings one doorbell after it publishes: sleep on it (no
        // polling), until a frame arrives, the missing frame's wait is over or
        // the poll interval passes (heartbeat, stop).
        const std::uint64_t now = monotonicNanos();
        std::uint64_t deadline = now + kPollNs;
        if (missingSince_) deadline = std::min(deadline, missingSince_ + waitNs_ + 1);
        doorbell_->waitForRing(getHotWait(c_), deadline, [&] {
            if (stop_.load(std::memory_order_relaxed)) return true;
            for (std::size_t w = 0; w < in_.size(); ++w)  // a frame ahead of next_ is no reason to wake: its worker cannot hold next_
                if (const FrameHeader* f = in_[w].tryPeek(); f && ((f->flags & kEndOfStream) ? !ended_[w] : f->sequence <= next_)) return true;
            return false;
        });
        return Step::Idle;
    }

private:
    void finishWithoutEndFrame() override { stats_.finish(); }

    // After the last frame in the output or the last declared lost, whichever is later.
    void resume() {
        const FrameHeader* last = out_->getLastPublished();
        next_ = std::max(last ? last->sequence + 1 : 0, stats_.upd().resumeSequence);
        stats_.upd().resumeSequence = next_;
    }

    void forward(const FrameHeader& f) {
        FrameHeader* o = claimUnlessStopping(*out_, getHotWait(c_), stop_);
        if (!o) return;  // stopping, and the filter reads no more
        std::memcpy(static_cast<void*>(o), &f, (f.flags & kEndOfStream) ? sizeof(FrameHeader) : layout_.frameBytes);
        o->stamp(Stamp::Sequenced) = monotonicNanos();
        out_->publish();
        ++stats_.upd().framesOut;
        stats_.publishIfDue();
    }

    const PipelineConfig& c_;
    const std::atomic<bool>& stop_;
    const bool fedInProcess_;
    const FrameLayout layout_;
    Stats stats_;
    const std::uint64_t waitNs_;
    std::vector<SpscRing<FrameHeader>> in_;
    std::optional<SpscRing<FrameHeader>> out_;
    std::optional<LatestValue<std::uint64_t>> doorbell_;
    std::vector<char> ended_;
    int endedCount_ = 0;
    std::uint64_t next_ = 0, missingSince_ = 0, endSequence_ = 0;
};

}  // namespace

std::unique_ptr<Stage> makeSequencer(const StageContext& ctx) { return std::make_unique<Sequencer>(ctx); }

}  // namespace rtmsk::pipeline
