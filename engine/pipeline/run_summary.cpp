#include "pipeline/run_summary.hpp"

#include <cstdio>

namespace rtmsk::pipeline {

RunSummary reportRun(const RunPlan& plan, const std::vector<StageReport>& stages, const RunEnd& end, bool quiet) {
    const PipelineConfig& c = plan.config;
    const Labels& labels = plan.labels;
    RunSummary summary;
    summary.restarts = end.restarts;
    StageStats acq{}, seq{}, rec{}, faults{};
    for (const StageReport& report : stages) {
            const StageSpec& spec = *report.spec;
            const StageStats& st = report.stats;
            const std::string role = spec.role;
            if (!spec.input) acq = st;
            if (!spec.output) rec = st;
            if (role == "sequencer") seq = st;
            if (role == "filter") faults.timeFaults += st.timeFaults, faults.clockDistrusted |= st.clockDistrusted;
            faults.outliers += st.outliers;
            if (role == "ik")
                for (int i = 0; i < kMaxOutlierMarkers; ++i) faults.outliersByMarker[i] += st.outliersByMarker[i];
            faults.resets += st.resets;
            faults.invalidPoses += st.invalidPoses;
            faults.soFailures += st.soFailures;
        }
    summary.acquired = acq.framesIn;
    summary.gapsFilled = acq.gapsFilled;
    summary.gapsUnfilled = acq.gapsUnfilled;
    summary.refused = acq.badSamples;
    summary.deviceLost = acq.deviceLost;
    summary.invalidPoses = faults.invalidPoses;
    summary.soFailures = faults.soFailures;
    summary.deviceClockDriftPpm = static_cast<double>(acq.clockDriftPpb) * 1e-3;
    summary.deviceClockResets = acq.clockResets;
    summary.dropped = acq.dropped;
    summary.takenFromWorkers = acq.lost;
    summary.lost = seq.lost;
    // A recorder that died reported its count a while before: the rows on disk are the truth.
    summary.recorded = end.salvagedRows >= 0 ? static_cast<std::uint64_t>(end.salvagedRows) : rec.framesIn;
    summary.lappedRecorder = rec.dropped;
    const std::uint64_t accounted = summary.refused + summary.dropped + summary.lost + summary.recorded + summary.lappedRecorder;
    summary.inFlight = summary.acquired > accounted ? summary.acquired - accounted : 0;
    summary.exitCode = end.failed || end.timedOut ? 1 : 0;
    const double span = rec.lastDoneNs > rec.firstAcquiredNs ? static_cast<double>(rec.lastDoneNs - rec.firstAcquiredNs) * 1e-9 : 0;
    summary.framesPerSecond = span > 0 && rec.framesIn > 1 ? static_cast<double>(rec.framesIn - 1) / span : 0;
    if (!quiet) {
        const auto n = [](std::uint64_t v) { return static_cast<unsigned long long>(v); };
        std::printf("\npipeline summary (instance %s)\n", c.instance.c_str());
        std::printf("  frames acquired %llu = refused (bad driver output) %llu + dropped at acquisition (IK behind) %llu\n"
                    "    + lost in the pipeline %llu + recorded %llu + recorder lapped %llu + %s %llu\n",
                    n(summary.acquired), n(summary.refused), n(summary.dropped), n(summary.lost), n(summary.recorded), n(summary.lappedRecorder),
                    end.recorderFailed ? "not written (the recorder failed)" : "in flight when a stage failed", n(summary.inFlight));
        std::printf("  before acquisition: device frames the driver reports lost (frame-number gaps, broken packets) %llu\n",
                    n(summary.deviceLost));
        if (summary.deviceClockDriftPpm != 0 || summary.deviceClockResets)
            std::printf("  device clock: %+.1f ppm against this host, %llu restarts (scheduled arrival = device time on this clock)\n",
                        summary.deviceClockDriftPpm, n(summary.deviceClockResets));
        std::printf("  of the lost: taken from a crashed or frozen IK worker %llu; stage restarts %llu\n", n(summary.takenFromWorkers),
                    n(summary.restarts));
        std::printf("  faults handled: driver values replaced %llu, time stamps not increasing %llu, filter restarts %llu, "
                    "marker outliers rejected %llu, IK restarts from the default pose %llu\n",
                    n(acq.badValues), n(acq.timeFaults), n(faults.timeFaults), n(faults.outliers), n(faults.resets));
        if (faults.clockDistrusted)
            std::printf("  device clock distrusted: its time stamps went back or stood still frame after frame; the filter used the frames' "
                        "arrival on this host from then on\n");
        if (faults.outliers) {
            std::string byMarker;
            for (std::size_t i = 0; i < labels.markers.size() && i < static_cast<std::size_t>(kMaxOutlierMarkers); ++i)
                if (faults.outliersByMarker[i]) byMarker += " " + labels.markers[i] + " " + std::to_string(faults.outliersByMarker[i]);
            std::printf("  marker outliers by marker (frames):%s\n", byMarker.c_str());
        }
        std::printf("  frames without a pose (fewer markers than ik.min_markers; flagged, NaN, not in the motion tables) %llu\n",
                    n(faults.invalidPoses));
        if (c.muscles.enabled)
            std::printf("  static optimisation (%zu muscles and reserves): frames not converged (flagged, kept) %llu\n", labels.actuators.size(),
                        n(faults.soFailures));
        if (c.gaps.enabled)
            std::printf("  marker gaps ([gaps]; marker-frames): filled from their bodies' other markers %llu, left missing %llu\n",
                        n(acq.gapsFilled), n(acq.gapsUnfilled));
        if (!labels.orientations.empty())
            std::printf("  IMU orientations missing (sensor-frames; IK tracked the other sensors) %llu of %llu\n", n(acq.imuDropouts),
                        n(acq.framesOut * labels.orientations.size()));
        std::printf("  throughput %.0f frames/s (first frame acquired to last frame done)\n", summary.framesPerSecond);
        if (end.handedOver)
            std::printf("  stages after IK run by the worker that finished the frame: taken over from another worker %llu times\n",
                        n(end.batonMoves));
        std::printf("  frames through each stage:");
        for (const StageReport& report : stages)
            std::printf(" %s %llu/%llu", report.name.c_str(), n(report.stats.framesIn), n(report.stats.framesOut));
        std::printf(" (in/out)\n");
        std::printf("  latency per span (us):                 p50      p99    p99.9      max\n");
        for (std::uint32_t k = 0; k < kNumSpans; ++k)
            std::printf("    %-34s %8.1f %8.1f %8.1f %8.1f\n", getSpanName(k), rec.p50[k] / 1e3, rec.p99[k] / 1e3, rec.p999[k] / 1e3, rec.max[k] / 1e3);
        std::string optional;
        if (c.muscles.enabled) optional += ", StaticOptimization_activation.sto, StaticOptimization_force.sto";
        if (!labels.reactions.empty()) optional += ", JointReaction_ReactionLoads.sto";
        if (!labels.contacts.empty()) optional += ", knee_contact.sto";
        std::printf("  output: %s/{ik.mot (IK), q.mot, qdot.sto, qddot.sto (filtered), tau.sto, joint_loads.sto (frames with a pose), "
                    "ik_marker_errors.sto, latency.sto (every frame)%s}\n",
                    c.output.directory.c_str(), optional.c_str());
        for (const std::string& st : end.stalls) std::printf("  STALLED: %s\n", st.c_str());
        if (end.failed) std::printf("  FAILED: %s\n", end.failure.c_str());
        if (end.timedOut) std::printf("  FAILED: the stop timed out and a stage was killed\n");
    }
    return summary;
}

}  // namespace rtmsk::pipeline
