#include "pipeline/channels.hpp"

#include <algorithm>

#include "common/error.hpp"

namespace rtmsk::pipeline {

const ChannelSpec& findChannel(const std::string& name) {
    for (const ChannelSpec& c : kChannels)
        if (name == c.name) return c;
    throw Error("no pipeline channel '" + name + "'");
}
std::uint32_t getChannelCapacity(const ChannelSpec& spec, std::uint32_t configuredCapacity) {
    const std::uint32_t capacity = configuredCapacity * spec.capacityFactor;
    return spec.kind == shm::ChannelKind::Spsc ? std::min(capacity, kStageRingCapacity) : capacity;
}
std::string getChannelName(const ChannelSpec& spec, int worker) { return spec.perWorker ? spec.name + std::to_string(worker) : spec.name; }
std::string getChannelName(const std::string& name, int worker) { return getChannelName(findChannel(name), worker); }
FrameLayout makeChannelLayout(const std::string& name, const FrameCounts& counts) { return FrameLayout::make(counts, findChannel(name).fields); }
std::string getStatsChannelName(const std::string& role, int index) { return "stats-" + role + (index >= 0 ? std::to_string(index) : std::string()); }

}  // namespace rtmsk::pipeline
