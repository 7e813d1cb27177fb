#pragma once
// The run's summary: every sample accounted for, the faults handled, the
// latency per span, and what went wrong, from each stage's last counts.
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/registry.hpp"
#include "pipeline/run_plan.hpp"
#include "pipeline/stats.hpp"

namespace rtmsk::pipeline {

// Every sample the driver delivered is in exactly one of: refused (bad
// driver output), dropped at acquisition, lost (declared by the sequencer;
// takenFromWorkers says how many of those a dead or frozen worker held),
// recorded, lapped by the recorder, or in flight when a stage failed.
struct RunSummary {
    std::uint64_t acquired = 0, refused = 0, dropped = 0, lost = 0, takenFromWorkers = 0, recorded = 0, lappedRecorder = 0, inFlight = 0;
    std::uint64_t deviceLost = 0;  // frames the device sent that never became samples (not part of `acquired`)
    double deviceClockDriftPpm = 0;  // live drivers: the device clock against this host's
    std::uint64_t deviceClockResets = 0;
    std::uint64_t invalidPoses = 0;  // frames with too few markers: recorded, flagged, no pose
    std::uint64_t soFailures = 0;    // frames whose static optimisation did not converge: recorded, flagged
    std::uint64_t gapsFilled = 0, gapsUnfilled = 0;  // [gaps]: marker-frames filled, and left missing
    std::uint64_t restarts = 0;  // stages restarted after a crash (IK workers, filter, dynamics)
    double framesPerSecond = 0;  // recorded frames per second of host time, first frame acquired to last frame done
    int exitCode = 0;  // 1 when a stage failed or a stop had to kill one
};

// One stage's last counts, as the supervisor read them at the end.
struct StageReport {
    std::string name;  // "ik0", "filter"
    const StageSpec* spec;
    StageStats stats;
};
// How the run ended, as the supervisor saw it.
struct RunEnd {
    bool failed = false, timedOut = false;
    std::string failure;
    std::vector<std::string> stalls;
    long salvagedRows = -1;  // rows the supervisor completed after the recorder died (-1: it did not die)
    bool recorderFailed = false;  // the recorder (or the process holding it) stopped with an error: what followed was never written
    std::uint64_t restarts = 0;
    bool handedOver = false;  // several workers ran the stages after IK in turn
    std::uint64_t batonMoves = 0;
};

// The summary; printed on stdout unless quiet.
RunSummary reportRun(const RunPlan& plan, const std::vector<StageReport>& stages, const RunEnd& end, bool quiet);

}  // namespace rtmsk::pipeline
