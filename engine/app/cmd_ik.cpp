// rtmsk ik: offline marker IK, driven by an OpenSim IK setup or by flags.
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "cli.hpp"
#include "common/error.hpp"
#include "tools/ik_tool.hpp"
#include "tools/imu_tool.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk::cli {

ProgressBar::ProgressBar(std::string label) : label_(std::move(label)), tty_(isatty(STDERR_FILENO)) {}

void ProgressBar::update(int done, int total) {
    const double frac = total > 0 ? static_cast<double>(done) / total : 1.0;
    if (tty_) {
        const int width = 40, filled = static_cast<int>(frac * width);
        std::fprintf(stderr, "\r%s [%.*s%*s] %d/%d", label_.c_str(), filled, "########################################",
                     width - filled, "", done, total);
        std::fflush(stderr);
    } else if (static_cast<int>(frac * 10) != lastDecile_) {
        lastDecile_ = static_cast<int>(frac * 10);
        std::fprintf(stderr, "%s %3d%% (%d/%d frames)\n", label_.c_str(), lastDecile_ * 10, done, total);
    }
}

void ProgressBar::finish() {
    if (tty_) std::fprintf(stderr, "\n");
}

namespace {

// An IMUInverseKinematicsTool setup: OpenSense's orientation tracking.
int runImuIkSetup(const Flags& flags) {
    ImuIkSetup setup = readImuIkSetup(flags.get("setup"));
    if (flags.has("model")) setup.modelFile = flags.get("model");
    if (flags.has("results-dir")) setup.resultsDirectory = flags.get("results-dir");
    if (flags.has("out")) setup.outputMotionFile = flags.get("out");
    if (flags.has("orientations")) setup.orientationsFile = flags.get("orientations");
    const ImuIkToolRun run = runImuIkTool(setup);
    printWarnings(run.warnings, flags.has("quiet"));
    const ImuIkResult& r = run.result;
    std::printf("IMU IK: %zu sensors, %d frames (%.3f to %.3f s); %.1f us per frame, %d not converged\n", r.sensors.size(),
                static_cast<int>(r.time.size()), r.time[0], r.time[r.time.size() - 1], 1e6 * r.solveSeconds / static_cast<double>(r.time.size()),
                r.unconverged);
    for (const std::string& w : writeImuIkOutputs(run, setup)) std::printf("wrote %s\n", w.c_str());
    return r.unconverged > 0 ? 3 : 0;
}

}  // namespace

int printIkReport(const Model& model, const IkTrialResult& result, const std::optional<GapFillSettings>& fillGaps, bool motionWritten) {
    const int nf = result.getNumFrames();
    double rmsMean = 0, maxAll = 0;
    long iterations = 0;
    const int invalid = result.countInvalid();
    for (int f = 0; f < nf; ++f) {
        if (result.markersUsed[f] >= result.minMarkers) rmsMean += result.rmsError[f] / (nf - invalid);
        if (result.markersUsed[f] >= result.minMarkers) maxAll = std::max(maxAll, result.maxError[f]);
        iterations += result.iterations[f];
    }
    const int unconverged = result.countUnconverged();
    std::printf("frames: %d   solve: %.1f frames/s (%.1f us/frame, %.1f iterations/frame)\n", nf, nf / result.solveSeconds,
                1e6 * result.solveSeconds / nf, static_cast<double>(iterations) / nf);
    std::printf("marker error: RMS %.2f mm (mean over frames), max %.2f mm\n", 1e3 * rmsMean, 1e3 * maxAll);
    if (fillGaps)
        std::printf("gaps filled: %d marker-frames placed from their clusters (markers_filled in the marker errors), gaps up to %g s\n",
                    result.markersFilled.sum(), fillGaps->maxGapS);
    if (invalid > 0) {
        std::printf("INVALID: %d frame(s) with fewer than %d markers, too few to determine the model (valid = 0 in the marker "
                    "errors; their poses are the solver's guess):",
                    invalid, result.minMarkers);
        for (int f = 0, shown = 0; f < nf && shown < 10; ++f)
            if (result.markersUsed[f] < result.minMarkers) std::printf(" t=%.3f", result.time[f]), ++shown;
        std::printf("%s\n", invalid > 10 ? " ..." : "");
    }
    for (const CoordinateAtBound& b : findCoordinatesAtBounds(model, result)) {
        const Coordinate& c = model.coordinates[static_cast<std::size_t>(b.coordinate)];
        const bool rotational = c.motionType == MotionType::Rotational;
        std::printf("AT A BOUND: %s sits at its %s bound (%g %s) in %.0f %% of the valid frames: the model cannot follow the markers there "
                    "(scale the model, or check the marker set)\n",
                    c.name.c_str(), b.upper ? "upper" : "lower", rotational ? b.bound * 180 / M_PI : b.bound, rotational ? "deg" : "m", 100 * b.fraction);
    }
    if (invalid > 0 && motionWritten)
        std::printf("the motion's last column, %s, marks each frame valid (1) or guessed (0); rtmsk id warns of the guessed ones\n", kIkValidColumn);
    if (unconverged > 0) {
        std::printf("NOT CONVERGED: %d frame(s):", unconverged);
        for (int f = 0, shown = 0; f < nf && shown < 10; ++f)
            if (!result.converged[f]) std::printf(" t=%.3f", result.time[f]), ++shown;
        std::printf("\n");
    }
    return unconverged;
}

int runIk(const Flags& flags) {
    if (flags.has("c3d") && flags.has("trc")) throw Error("give --trc or --c3d, not both");
    if (flags.has("axes") && !flags.has("c3d")) throw Error("--axes applies to --c3d input (a TRC is read in the model's axes)");
    if (flags.has("setup") && isImuIkSetup(flags.get("setup"))) return runImuIkSetup(flags);
    if (flags.has("orientations")) throw Error("--orientations applies to an IMUInverseKinematicsTool setup");
    IkSetup setup;
    if (flags.has("setup")) {
        setup = readIkSetup(flags.get("setup"));
    } else {
        if (!flags.has("model") || !(flags.has("trc") || flags.has("c3d")) || !flags.has("out"))
            throw Error("give --setup <file>, or --model, --trc (or --c3d) and --out");
        setup.reportErrors = false;
    }
    // Explicit flags override the setup file.
    if (flags.has("model")) setup.modelFile = flags.get("model");
    if (flags.has("trc")) setup.markerFile = flags.get("trc");
    if (flags.has("out")) setup.outputMotionFile = flags.get("out");
    if (flags.has("results-dir")) setup.resultsDirectory = flags.get("results-dir");
    if (flags.has("tasks")) setup.tasks = readIkTaskSet(flags.get("tasks"));
    if (flags.has("accuracy")) setup.accuracy = getNumber(flags, "accuracy");
    if (flags.has("constraint-weight")) setup.constraintWeight = getNumber(flags, "constraint-weight");
    if (const auto tr = parseTimeRange(flags)) setup.timeRange = tr;
    if (flags.has("report-errors")) setup.reportErrors = true;
    if (flags.has("report-marker-locations")) setup.reportMarkerLocations = true;
    if (setup.outputMotionFile.empty()) throw Error("no output file: give --out or <output_motion_file> in the setup");
    const bool quiet = flags.has("quiet");

    IkToolOptions options;
    if (flags.has("c3d")) options.c3d = getC3dInputOptions(flags);
    if (flags.has("min-markers")) {
        const double v = getNumber(flags, "min-markers");
        if (!(v >= 0 && v == static_cast<int>(v))) throw Error("--min-markers needs a whole number of markers");
        options.minMarkers = static_cast<int>(v);
    }
    if (flags.has("fill-gaps")) {
        options.fillGaps.emplace();
        if (flags.has("max-gap")) options.fillGaps->maxGapS = getNumber(flags, "max-gap", 0, 60);
    }
    ProgressBar bar("ik");
    if (!quiet) options.progress = [&](int d, int t) { bar.update(d, t); };
    const IkToolRun run = runIkTool(setup, options);
    if (!quiet) bar.finish();
    const Model& model = run.model;
    printWarnings(run.warnings, quiet);
    std::fprintf(stderr, "model %s: %zu bodies, %d coordinates, %zu markers, %zu couplers (%s)\n", model.name.c_str(), model.bodies.size() - 1,
                 model.getNumCoordinates(), model.markers.size(), model.couplers.size(), std::isinf(setup.constraintWeight) ? "exact" : "penalty");
    const std::vector<std::string> written = writeIkOutputs(run, setup);

    const int unconverged = printIkReport(model, run.result, options.fillGaps, true);
    for (const auto& w : written) std::printf("wrote %s\n", w.c_str());
    return unconverged > 0 ? 3 : 0;
}

}  // namespace rtmsk::cli
