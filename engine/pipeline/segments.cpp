#include "pipeline/segments.hpp"

#include <sys/statvfs.h>

#include <algorithm>
#include <cstring>
#include <fstream>

#include "common/error.hpp"
#include "pipeline/registry.hpp"

namespace rtmsk::pipeline {

using namespace rtmsk::shm;

namespace {
// A "<key>: <n> kB" line of /proc/meminfo, in bytes; 0 if absent.
std::uint64_t readMemInfoBytes(const std::string& key) {
    std::ifstream in("/proc/meminfo");
    std::string line;
    while (std::getline(in, line))
        if (line.compare(0, key.size(), key) == 0) return std::strtoull(line.c_str() + key.size(), nullptr, 10) * 1024;
    return 0;
}
}  // namespace

// An instance whose stages still run (their supervisor was killed) is busy:
// a second run would share their channels and files.
void refuseLiveStages(const PipelineConfig& c) {
    for (const StageSpec& spec : getStageRegistry())
        for (int i = 0; i < (spec.perWorker ? kMaxIkWorkers : 1); ++i) {  // an old run may have had more workers
            StageStats s{};
            try {
                auto slot = LatestValue<StageStats>::attach(c.instance, getStatsChannelName(spec, i));
                slot.read(s);
            } catch (const std::exception&) {
                continue;  // no such segment: nothing of an old run
            }
            if (isStageProcessAlive(s))
                throw Error("instance '" + c.instance + "' is still in use: stage " + spec.role + (spec.perWorker ? " " + std::to_string(i) : "") +
                            " (pid " + std::to_string(s.pid) + ") of an earlier run is running. Wait for it to finish, stop it (kill " +
                            std::to_string(s.pid) + "), or choose another `instance`");
        }
}

// The segments' size, refused before anything is created when the machine
// cannot hold it (tmpfs would otherwise fail page by page, or the OOM killer).
std::uint64_t checkMemory(const PipelineConfig& c, const FrameCounts& counts) {
    std::uint64_t need = 0;
    for (const ChannelSpec& spec : kChannels) {
        if (!isChannelUsed(spec, c)) continue;
        const std::uint64_t frame = FrameLayout::make(counts, spec.fields).frameBytes;
        // Header page, control block and slots (a cache line of slot head at most, then the frame).
        need += countInstances(spec, c) *
                (8192 + std::uint64_t{getChannelCapacity(spec, c.channels.capacity)} * (64 + roundUpToCacheLine(frame)));
    }
    struct statvfs fs{};
    const std::uint64_t shmFree = statvfs("/dev/shm", &fs) == 0 ? std::uint64_t{fs.f_bavail} * fs.f_frsize : 0;
    const std::uint64_t available = readMemInfoBytes("MemAvailable:");
    const std::uint64_t limit = std::min(shmFree ? shmFree : available, available ? available : shmFree);
    if (limit && need > limit / 10 * 8)
        throw Error(c.file + ": 'channels.capacity' = " + std::to_string(c.channels.capacity) + " needs " + std::to_string(need >> 20) +
                    " MiB of shared memory, more than this machine can spare (" + std::to_string(shmFree >> 20) + " MiB free in /dev/shm, " +
                    std::to_string(available >> 20) + " MiB available): choose a smaller capacity");
    return need;
}

void createRunSegments(const RunPlan& plan, RunSegments& out, const std::function<bool()>& stopRequested) {
    const PipelineConfig& c = plan.config;
    const FrameCounts& counts = plan.counts;
    for (const ChannelSpec& spec : kChannels) {
        if (!isChannelUsed(spec, c)) continue;
        const std::uint32_t bytes = FrameLayout::make(counts, spec.fields).frameBytes,
                            capacity = getChannelCapacity(spec, c.channels.capacity);
        for (int w = 0; w < countInstances(spec, c); ++w) {
            if (stopRequested && stopRequested()) throw Error("stopped while starting (a signal): nothing was recorded, and nothing is left in /dev/shm");
            const std::string name = getChannelName(spec, w);
            switch (spec.kind) {
                case ChannelKind::WorkQueue: out.queues.push_back(WorkQueue<FrameHeader>::create(c.instance, name, capacity, bytes)); break;
                case ChannelKind::Spsc: out.rings.push_back(SpscRing<FrameHeader>::create(c.instance, name, capacity, bytes)); break;
                case ChannelKind::Broadcast: out.broadcasts.push_back(BroadcastRing<FrameHeader>::create(c.instance, name, capacity, bytes)); break;
                case ChannelKind::LatestValue:
                case ChannelKind::Baton:
                case ChannelKind::ReadersAsleep: throw Error("channel " + name + ": " + toString(spec.kind) + " channels carry no frames");
            }
        }
    }
    out.ikDoorbell.emplace(LatestValue<std::uint64_t>::create(c.instance, channel::kIkDoorbell));
    for (int w = 0; w < c.ik.workers && c.ik.workers > 1; ++w)
        out.ikPoses.push_back(LatestValue<IkPose>::create(c.instance, channel::kIkPose + std::to_string(w), IkPose::getBytes(counts.coordinates)));
    for (const ProcessSpec& process : getProcessLayout(c))
        if (isHandedOver(process, c))
            out.chainBaton.emplace(Baton::create(c.instance, channel::kChainBaton, getHandoverStateBytes(process)));
    const std::vector<std::uint64_t> words = encodePipelineInfo(plan.labels, makeChannelLayout(channel::kOutput, counts), monotonicNanos());
    const auto infoBytes = static_cast<std::uint32_t>(8 * words.size());
    const auto info = allocateSized<PipelineInfo>(infoBytes);
    std::memcpy(static_cast<void*>(info.get()), words.data(), infoBytes);
    out.info.emplace(LatestValue<PipelineInfo>::create(c.instance, channel::kInfo, infoBytes));
    out.info->write(info[0]);
    const std::vector<std::uint8_t> config = encodeConfig(c);
    const auto planBytes = static_cast<std::uint32_t>((sizeof(PlanBlob) + config.size() + 7) / 8 * 8);  // a slot holds whole words
    const auto blob = allocateSized<PlanBlob>(planBytes);
    blob[0].bytes = config.size();
    std::memcpy(reinterpret_cast<std::uint8_t*>(&blob[0] + 1), config.data(), config.size());
    out.plan.emplace(LatestValue<PlanBlob>::create(c.instance, channel::kPlan, planBytes));
    out.plan->write(blob[0]);
}

std::vector<std::string> listRunSegments(const PipelineConfig& c) {
    std::vector<std::string> names;
    for (const ChannelSpec& spec : kChannels)
        for (int w = 0; w < countInstances(spec, c); ++w) {
            names.push_back(getChannelName(spec, w));
            if (spec.kind == ChannelKind::Broadcast) names.push_back(BroadcastRing<FrameHeader>::getAsleepChannel(getChannelName(spec, w)));
        }
    for (const StageSpec& spec : getStageRegistry())
        for (int i = 0; i < countInstances(spec, c); ++i) names.push_back(getStatsChannelName(spec, i));
    names.emplace_back(channel::kInfo);
    names.emplace_back(channel::kPlan);
    names.emplace_back(channel::kIkDoorbell);
    for (int w = 0; w < kMaxIkWorkers; ++w) names.push_back(channel::kIkPose + std::to_string(w));  // an old run may have had more workers
    names.emplace_back(channel::kChainBaton);
    return names;
}

void unlinkRunSegments(const PipelineConfig& c) {
    for (const std::string& name : listRunSegments(c)) shm::Segment::unlinkName(c.instance, name);
}

}  // namespace rtmsk::pipeline
