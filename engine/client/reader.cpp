#include "client/reader.hpp"

#include <algorithm>
#include <optional>

#include "shm/broadcast_ring.hpp"
#include "shm/latest_value.hpp"

namespace rtmsk::client {

using namespace rtmsk::shm;
using pipeline::PipelineInfo;

namespace {
int indexOf(const std::vector<std::string>& names, const std::string& name) {
    const auto it = std::find(names.begin(), names.end(), name);
    return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

Labels toLabels(const PipelineInfo& info) {
    Labels l;
    l.modelName = info.modelName;
    l.modelFile = info.modelFile;
    for (std::uint32_t i = 0; i < info.numCoordinates; ++i) {
        l.coordinates.emplace_back(info.coordinateNames[i]);
        l.coordinateUnits.emplace_back(info.coordinateUnits[i]);
        l.forces.emplace_back(info.forceNames[i]);
        l.forceUnits.emplace_back(info.forceUnits[i]);
    }
    for (std::uint32_t j = 0; j < info.numJoints; ++j) {
        l.joints.emplace_back(info.jointNames[j]);
        l.jointParent.push_back(info.jointParent[j]);
    }
    l.numPlates = static_cast<int>(info.numPlates);
    return l;
}
}  // namespace

int Labels::findCoordinate(const std::string& name) const { return indexOf(coordinates, name); }
int Labels::findForce(const std::string& name) const { return indexOf(forces, name); }
int Labels::findJoint(const std::string& name) const { return indexOf(joints, name); }

struct Reader::Impl {
    std::string instance;
    std::optional<BroadcastRing<Frame>> output;
    Labels labels;
    std::uint64_t generation = 0, missedBefore = 0;
    Frame frame{};

    void attach() {
        try {
            auto info = LatestValue<PipelineInfo>::attach(instance, "info", Access::ReadOnly);
            PipelineInfo i{};
            if (info.read(i) == 0) throw NotRunning("pipeline '" + instance + "' is starting (no labels yet)");
            if (i.layoutVersion != PipelineInfo::kLayoutVersion)
                throw NotRunning("pipeline '" + instance + "' publishes frame layout " + std::to_string(i.layoutVersion) +
                                 ", this reader understands " + std::to_string(PipelineInfo::kLayoutVersion));
            auto ring = BroadcastRing<Frame>::attachReader(instance, "output", Access::ReadOnly);
            if (output) missedBefore += output->getLost();
            output.emplace(std::move(ring));
            labels = toLabels(i);
            generation = i.startedNs;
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
std::uint64_t Reader::getGeneration() const { return impl_->generation; }
const std::string& Reader::getInstance() const { return impl_->instance; }
std::uint64_t Reader::getMissed() const { return impl_->missedBefore + (impl_->output ? impl_->output->getLost() : 0); }
bool Reader::isRunning() const { return impl_->output && !impl_->output->updSegment().isCreatorGone(); }

const Frame* Reader::waitNext(std::chrono::nanoseconds timeout) {
    const std::uint64_t deadline = monotonicNanos() + static_cast<std::uint64_t>(timeout.count());
    for (;;) {
        // Slices of at most 100 ms, so a pipeline that went away is noticed.
        const std::uint64_t slice = std::min<std::uint64_t>(deadline, monotonicNanos() + 100'000'000ull);
        if (impl_->output && impl_->output->read(impl_->frame, WaitStrategy::SpinThenFutex, slice)) return &impl_->frame;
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
        return impl_->output->tryRead(impl_->frame) == ReadStatus::Ok ? &impl_->frame : nullptr;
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
        if (impl_->output)
            waitUntil(impl_->output->updDataReady(), WaitStrategy::SpinThenFutex, slice,
                      [&] { return (f = impl_->output->tryPeek(position)) != nullptr; }, true);
        if (f) return f;
        if (monotonicNanos() >= deadline) return nullptr;
        impl_->reattachIfGone();
    }
}

bool Reader::isIntact(std::uint64_t position) const { return impl_->output && impl_->output->isIntact(position); }

}  // namespace rtmsk::client
