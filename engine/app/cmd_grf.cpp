// rtmsk events and rtmsk grf: gait events, and ground reactions predicted
// from kinematics, offline (tools/grf_prediction_tool.hpp).
#include <cmath>
#include <cstdio>

#include "cli.hpp"
#include "common/error.hpp"
#include "common/text.hpp"
#include "io/table_io.hpp"
#include "parsers/setup/ik_setup.hpp"
#include "tools/grf_prediction_tool.hpp"
#include "tools/tool_support.hpp"

namespace rtmsk::cli {

namespace {

// A trial's markers (--trc, or --c3d without --coordinates): solved by IK
// first, as rtmsk ik would with the same flags, what it could not solve said.
Table solveMarkerTrial(const Flags& flags, GrfPredictionOptions& o) {
    IkSetup setup;
    setup.modelFile = o.modelFile;
    setup.markerFile = flags.get("trc");
    if (flags.has("tasks")) setup.tasks = readIkTaskSet(flags.get("tasks"));
    setup.timeRange = parseTimeRange(flags);
    IkToolOptions options;
    if (!flags.has("trc")) options.c3d = getC3dInputOptions(flags);
    const std::string trial = flags.has("trc") ? flags.get("trc") : flags.get("c3d");
    const bool quiet = flags.has("quiet");
    ProgressBar bar("ik");
    if (!quiet) options.progress = [&](int d, int t) { bar.update(d, t); };
    const IkToolRun ik = runIkTool(setup, options);
    if (!quiet) bar.finish();
    printWarnings(ik.warnings, quiet);
    std::printf("IK of %s: %d frames\n", trial.c_str(), ik.result.getNumFrames());
    printIkReport(ik.model, ik.result, std::nullopt, false);
    o.coordinatesFile = trial + " (IK)";
    o.coordinateSources = ik.inputs;
    return makeIkMotionTable(ik.model, ik.result);
}

GrfPredictionOptions getPredictionOptions(const Flags& flags) {
    const bool fromMarkers = !flags.has("coordinates") && (flags.has("trc") || flags.has("c3d"));
    if (!flags.has("model") || !(flags.has("coordinates") || fromMarkers))
        throw Error("give --model <m.osim> and --coordinates <ik.mot> (any IK result: markers or IMUs), or a trial's markers: --trc or --c3d");
    if (flags.has("coordinates") && flags.has("trc")) throw Error("give --coordinates <ik.mot> or --trc <markers.trc>, not both");
    GrfPredictionOptions o;
    o.modelFile = flags.get("model");
    o.coordinatesFile = flags.get("coordinates");
    if (fromMarkers) o.coordinates = solveMarkerTrial(flags, o);
    if (flags.has("cutoff")) o.cutoffHz = getNumber(flags, "cutoff", -1, 1000);
    o.timeRange = parseTimeRange(flags);
    o.eventSource = parseGaitEventSource(flags.get("method", "zeni"));
    if (flags.get("floor-height") == "auto") o.estimateFloor = true;
    else if (flags.has("floor-height")) o.floorHeight = getNumber(flags, "floor-height", -100, 100);
    if (flags.has("mass")) o.massKg = getNumber(flags, "mass", 1, 500);
    if (flags.has("threshold")) o.eventSettings.plateThresholdN = getNumber(flags, "threshold", 1, 5000);
    o.rootFromFeet = flags.has("root-from-feet");
    o.onTreadmill = flags.has("treadmill");
    if (o.onTreadmill && !o.rootFromFeet) throw Error("--treadmill belongs to --root-from-feet: a measured pelvis needs no belt taken out");
    return o;
}

bool hasPlates(const Flags& flags) { return flags.has("compare") || flags.has("c3d"); }

MeasuredGroundReactions readPlates(const Flags& flags, const GrfPredictionRun& run, const GrfPredictionOptions& o) {
    if (flags.has("compare") && flags.has("c3d")) throw Error("give --compare <external_loads.xml> or --c3d <trial.c3d>, not both");
    std::optional<C3dInputOptions> c3d;
    if (flags.has("c3d")) c3d = getC3dInputOptions(flags);
    return readMeasuredGroundReactions(run.model, flags.get("compare"), c3d, o.eventSettings);
}

}  // namespace

int runEvents(const Flags& flags) {
    GrfPredictionOptions o = getPredictionOptions(flags);
    o.predict = false;
    o.causal = flags.has("causal");
    const bool quiet = flags.has("quiet");
    const GrfPredictionRun run = runGrfPredictionTool(o);
    printWarnings(run.warnings, quiet);
    int strikes = 0, offs = 0;
    for (const GaitEvent& e : run.events) (e.type == GaitEventType::HeelStrike ? strikes : offs)++;
    std::printf("%s: %d frames, %d heel strikes and %d toe offs (%s%s)\n", o.coordinatesFile.c_str(), static_cast<int>(run.time.size()), strikes, offs,
                toString(o.eventSource), o.causal ? ", causal" : "");
    if (hasPlates(flags)) {
        const MeasuredGroundReactions plates = readPlates(flags, run, o);
        const GaitEventComparison c = compareGaitEvents(plates.events, run.events);
        std::printf("against the plates (%s, %g N): %d plate events, %d matched; %.1f %% within 17 ms, %.1f %% within 34 ms; "
                    "mean bias %+.1f ms, worst %.1f ms",
                    plates.description.c_str(), o.eventSettings.plateThresholdN, c.reference, c.matched, c.matched ? 100.0 * c.within1 / c.matched : 0.0,
                    c.matched ? 100.0 * c.within2 / c.matched : 0.0, 1000 * c.meanBias, 1000 * c.maxAbsError);
        if (o.causal) std::printf("; latency p95 %.1f ms", 1000 * c.p95Latency);
        std::printf("\n");
        if (!quiet)
            for (std::size_t k = 0, m = 0; k < plates.events.size(); ++k) {
                const GaitEvent& e = plates.events[k];
                bool found = false;
                for (const GaitEvent& d : run.events) found = found || (d.foot == e.foot && d.type == e.type && std::abs(d.time - e.time) <= 0.15);
                std::printf("  plate %-5s %-11s %8.4f s  %s\n", kFootNames[e.foot], toString(e.type), e.time,
                            found ? (text::formatShortest(std::round(1e4 * c.errors[m++]) / 10) + " ms").c_str() : "no event within 150 ms");
            }
    }
    const std::string out = flags.get("out");
    if (!out.empty()) {
        refuseOutputsOverInputs({out}, run.inputs);
        writeTextFile(out, formatGaitEvents(run.events));
        std::printf("wrote %s\n", out.c_str());
    } else if (!quiet) {
        std::fputs(formatGaitEvents(run.events).c_str(), stdout);
    }
    return 0;
}

int runGrf(const Flags& flags) {
    const GrfPredictionOptions o = getPredictionOptions(flags);
    const bool quiet = flags.has("quiet");
    if (!flags.has("out") && !hasPlates(flags)) throw Error("give --out <predicted_grf.mot>, --compare <external_loads.xml> or --c3d <trial.c3d>");
    const GrfPredictionRun run = runGrfPredictionTool(o);
    printWarnings(run.warnings, quiet);
    std::printf("%s: %d frames, %zu gait events (%s); floor at %.4f m (%s); %.2f us/frame\n", o.coordinatesFile.c_str(),
                static_cast<int>(run.time.size()), run.events.size(), toString(o.eventSource), run.floorHeight, run.floorSource.c_str(),
                1e6 * run.secondsPerFrame);
    if (hasPlates(flags)) {
        const MeasuredGroundReactions plates = readPlates(flags, run, o);
        const GrfComparison c = compareWithPlates(run, plates, run.coordinates, o.cutoffHz);
        std::fputs(formatGrfComparison(c, "predicted against " + plates.description).c_str(), stdout);
    }
    if (flags.has("out"))
        for (const std::string& w : writeGrfPredictionOutputs(run, flags.get("out"), o.rootFromFeet)) std::printf("wrote %s\n", w.c_str());
    return 0;
}

}  // namespace rtmsk::cli
