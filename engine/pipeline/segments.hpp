#pragma once
// The segments of one run: created by the supervisor before any stage
// starts and living as long as it, so a crashing stage never takes a
// channel down with it, and removed by it at the end (or, when the
// supervisor died, by the sink: stage_runtime.cpp).
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/channels.hpp"
#include "pipeline/run_plan.hpp"
#include "pipeline/stats.hpp"
#include "shm/baton.hpp"
#include "shm/broadcast_ring.hpp"
#include "shm/latest_value.hpp"
#include "shm/spsc_ring.hpp"
#include "shm/work_queue.hpp"

namespace rtmsk::pipeline {

// Every segment of one run, created here and living as long as the
// supervisor, so a crashing stage never takes a channel down with it.
struct RunSegments {
    std::vector<shm::WorkQueue<FrameHeader>> queues;
    std::vector<shm::SpscRing<FrameHeader>> rings;
    std::vector<shm::BroadcastRing<FrameHeader>> broadcasts;
    std::vector<shm::LatestValue<StageStats>> stats;
    std::optional<shm::LatestValue<PipelineInfo>> info;
    std::optional<shm::LatestValue<PlanBlob>> plan;
    std::optional<shm::LatestValue<std::uint64_t>> ikDoorbell;
    std::vector<shm::LatestValue<IkPose>> ikPoses;  // one per worker, with several
    std::optional<shm::Baton> chainBaton;  // a chain handed over between several workers (isHandedOver)

    // Only what this run created: a name another run or user holds is never removed.
    void unlinkAll() {
        if (ikDoorbell) ikDoorbell->updSegment().unlink();
        for (auto& p : ikPoses) p.updSegment().unlink();
        if (chainBaton) chainBaton->updSegment().unlink();
        for (auto& q : queues) q.updSegment().unlink();
        for (auto& r : rings) r.updSegment().unlink();
        for (auto& b : broadcasts) b.updSegment().unlink();
        for (auto& st : stats) st.updSegment().unlink();
        if (info) info->updSegment().unlink();
        if (plan) plan->updSegment().unlink();
    }
};

// An instance whose stages still run (their supervisor was killed) is busy:
// a second run would share their channels and files. Refused, naming the stage and its pid.
void refuseLiveStages(const PipelineConfig& c);
// The segments' size, refused before anything is created when the machine
// cannot hold it (tmpfs would otherwise fail page by page, or the OOM killer).
std::uint64_t checkMemory(const PipelineConfig& c, const FrameCounts& counts);  // the bytes the segments need
// Every channel this configuration uses, the IK doorbell (and, with several
// workers, their poses), the chain's baton
// where one is handed over, and the plan and info segments, published.
// Statistics slots are the supervisor's to add, one per stage process.
// stopRequested is asked before each segment: a Ctrl-C while gigabytes are
// reserved stops the start-up there (an Error), and what was made is removed.
void createRunSegments(const RunPlan& plan, RunSegments& out, const std::function<bool()>& stopRequested = {});

// Every segment name of one run (channels, statistics, info, plan), and their removal.
std::vector<std::string> listRunSegments(const PipelineConfig& config);
void unlinkRunSegments(const PipelineConfig& config);

}  // namespace rtmsk::pipeline
