#include "rtmsk/reader.hpp"

#include <algorithm>
#include <optional>

#include "shm/broadcast_ring.hpp"
#include "shm/latest_value.hpp"

namespace rtmsk::client {

using namespace rtmsk::shm;
using pipeline::FrameHeader;
using pipeline::PipelineInfo;

struct Reader::Impl {
    std::string instance;
    std::optional<BroadcastRing<FrameHeader>> output;
    Labels labels;
    pipeline::FrameLayout layout;
    std::uint64_t generation = 0, missedBefore = 0;
    // The reader's own copy of a frame, sized once per attach (never per frame).
    std::unique_ptr<FrameHeader[]> frameBuffer;
    Frame* frame = nullptr;

    void attach() {
        try {
            auto infoSlot = LatestValue<PipelineInfo>::attachAnySize(instance, "info", Access::ReadOnly);
            const std::size_t bytes = infoSlot.getFrameBytes();
            const auto info = pipeline::allocateSized<PipelineInfo>(bytes);
            if (infoSlot.read(info[0]) == 0) throw NotRunning("pipeline '" + instance + "' is starting (no labels yet)");
            Labels decoded;
            try {
                decoded = pipeline::decodePipelineInfo(info[0], bytes);
            } catch (const std::exception& e) {
                throw NotRunning("pipeline '" + instance + "': " + e.what());
            }
            const pipeline::FrameLayout& l = info[0].output;
            auto ring = BroadcastRing<FrameHeader>::attachReader(instance, "output", Access::ReadOnly, l.frameBytes);
            if (output) missedBefore += output->getLost();
            output.emplace(std::move(ring));
            frameBuffer = pipeline::allocateSized<FrameHeader>(l.frameBytes);
            frame = frameBuffer.get();
            labels = std::move(decoded);
            layout = l;
            generation = info[0].startedNs;
        } catch (const NotRunning&) {
            throw;
        } catch (const std::exception& e) {
            throw NotRunning("no rtmsk pipeline '" + instance + "' is running (" + e.what() + "); start one with `rtmsk run <config.toml>`");
        }
    }
    // After the pipeline went away: attach to its successor if one runs.
    bool reattachIfGone() {
        if (output && !output->updSegment().isCreatorGone()) return true;
        try {
            attach();
            return !output->updSegment().isCreatorGone();
        } catch (const NotRunning&) {
            return false;
        }
    }
};

Reader::Reader(std::string instance) : impl_(std::make_unique<Impl>()) {
    impl_->instance = std::move(instance);
    impl_->attach();
    if (impl_->output->updSegment().isCreatorGone())
        throw NotRunning("pipeline '" + impl_->instance + "' has stopped (its segments remain from a run that ended abnormally)");
}
Reader::~Reader() = default;
Reader::Reader(Reader&&) noexcept = default;
Reader& Reader::operator=(Reader&&) noexcept = default;

const Labels& Reader::getLabels() const { return impl_->labels; }
const pipeline::FrameLayout& Reader::getLayout() const { return impl_->layout; }
std::uint64_t Reader::getGeneration() const { return impl_->generation; }
const std::string& Reader::getInstance() const { return impl_->instance; }
std::uint64_t Reader::getMissed() const { return impl_->missedBefore + (impl_->output ? impl_->output->getLost() : 0); }
bool Reader::isRunning() const { return impl_->output && !impl_->output->updSegment().isCreatorGone(); }

const Frame* Reader::waitNext(std::chrono::nanoseconds timeout) {
    const std::uint64_t deadline = monotonicNanos() + static_cast<std::uint64_t>(timeout.count());
    for (;;) {
        // Slices of at most 100 ms, so a pipeline that went away is noticed.
        const std::uint64_t slice = std::min<std::uint64_t>(deadline, monotonicNanos() + 100'000'000ull);
        if (impl_->output && impl_->output->read(*impl_->frame, WaitStrategy::SpinThenFutex, slice)) return impl_->frame;
        if (monotonicNanos() >= deadline) return nullptr;
        if (!impl_->reattachIfGone()) {
            timespec pause{0, 10'000'000};
            nanosleep(&pause, nullptr);
        }
    }
}

const Frame* Reader::pollLatest() {
    const auto takeNewest = [this]() -> const Frame* {
        impl_->output->skipToNewest();
        return impl_->output->tryRead(*impl_->frame) == ReadStatus::Ok ? impl_->frame : nullptr;
    };
    if (const Frame* f = takeNewest()) return f;
    // Only when nothing is new: probing whether the pipeline is gone costs syscalls.
    if (!impl_->output->updSegment().isCreatorGone() || !impl_->reattachIfGone()) return nullptr;
    return takeNewest();
}

const Frame* Reader::peekNext(std::chrono::nanoseconds timeout, std::uint64_t& position) {
    const std::uint64_t deadline = monotonicNanos() + static_cast<std::uint64_t>(timeout.count());
    for (;;) {
        const Frame* f = nullptr;
        const std::uint64_t slice = std::min<std::uint64_t>(deadline, monotonicNanos() + 100'000'000ull);
        if (impl_->output) impl_->output->waitForData(WaitStrategy::SpinThenFutex, slice, [&] { return (f = impl_->output->tryPeek(position)) != nullptr; });
        if (f) return f;
        if (monotonicNanos() >= deadline) return nullptr;
        impl_->reattachIfGone();
    }
}

bool Reader::isIntact(std::uint64_t position) const { return impl_->output && impl_->output->isIntact(position); }

}  // namespace rtmsk::client
