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
    if (setup.modelFile.empty()) throw Error(setup.setupFile + " names no <model_file>; give --model (a calibrated model)");
    const Model model = loadOsimModel(setup.modelFile);
    std::vector<std::string> warnings;
    const ImuIkResult r = runImuIk(model, setup, &warnings);
    for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
    std::printf("IMU IK: %zu sensors, %d frames (%.3f to %.3f s); %.1f us per frame, %d not converged\n", r.sensors.size(),
                static_cast<int>(r.time.size()), r.time[0], r.time[r.time.size() - 1], 1e6 * r.solveSeconds / static_cast<double>(r.time.size()),
                r.unconverged);
    const std::filesystem::path dir = setup.resultsDirectory.empty() ? std::filesystem::path(".") : std::filesystem::path(setup.resultsDirectory);
    std::filesystem::create_directories(dir);
    const std::string name = setup.outputMotionFile.empty() ? "ik_" + std::filesystem::path(setup.orientationsFile).stem().string() + ".mot"
                                                            : setup.outputMotionFile;
    const std::string motion = (dir / name).string();
    writeTable(motion, makeCoordinatesTable(model, r.time, r.q));
    std::printf("wrote %s\n", motion.c_str());
    if (setup.reportErrors) {
        const std::string errors = (dir / (std::filesystem::path(name).stem().string() + "_orientationErrors.sto")).string();
        writeTable(errors, makeOrientationErrorsTable(r));
        std::printf("wrote %s\n", errors.c_str());
    }
    return r.unconverged > 0 ? 3 : 0;
}

}  // namespace

int runIk(int argc, char** argv) {
    const Flags flags = parseFlags(argc, argv, {"setup", "model", "trc", "c3d", "axes", "tasks", "out", "results-dir", "accuracy",
                                                "constraint-weight", "time-range", "min-markers", "orientations"},
                                   {"report-errors", "report-marker-locations", "quiet"});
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
    auto number = [&](const std::string& key) {
        double v;
        if (!text::parseDoubleToken(flags.get(key), v)) throw Error("--" + key + " needs a number, got '" + flags.get(key) + "'");
        return v;
    };
    if (flags.has("accuracy")) setup.accuracy = number("accuracy");
    if (flags.has("constraint-weight")) setup.constraintWeight = number("constraint-weight");
    if (const auto tr = parseTimeRange(flags)) setup.timeRange = tr;
    if (flags.has("report-errors")) setup.reportErrors = true;
    if (flags.has("report-marker-locations")) setup.reportMarkerLocations = true;
    if (setup.outputMotionFile.empty()) throw Error("no output file: give --out or <output_motion_file> in the setup");
    const bool quiet = flags.has("quiet");

    LoadReport report;
    const Model model = loadOsimModel(setup.modelFile, &report);
    if (!quiet)
        for (const auto& w : report.warnings) std::fprintf(stderr, "%s\n", w.c_str());
    const MarkerTrajectories trc = flags.has("c3d") ? readC3dInput(flags, nullptr, quiet).markers : readTrc(setup.markerFile);
    Table coordinateFile;
    IkTrialOptions options;
    options.settings.accuracy = setup.accuracy;
    options.settings.constraintWeight = setup.constraintWeight;
    options.timeRange = setup.timeRange;
    options.tasks = setup.tasks;
    options.markerLocations = setup.reportMarkerLocations;
    if (flags.has("min-markers")) {
        const double v = number("min-markers");
        if (!(v >= 0 && v == static_cast<int>(v))) throw Error("--min-markers needs a whole number of markers");
        options.minMarkers = static_cast<int>(v);
    }
    if (!setup.coordinateFile.empty()) {
        coordinateFile = readTable(setup.coordinateFile);
        options.coordinateFile = &coordinateFile;
    }
    std::fprintf(stderr, "model %s: %zu bodies, %d coordinates, %zu markers, %zu couplers (%s)\n", model.name.c_str(),
                 model.bodies.size() - 1, model.getNumCoordinates(), model.markers.size(), model.couplers.size(),
                 std::isinf(setup.constraintWeight) ? "exact" : "penalty");
    ProgressBar bar("ik");
    std::vector<std::string> warnings;
    const IkTrialResult result = runIkTrial(model, trc, options, quiet ? ProgressCallback{} : [&](int d, int t) { bar.update(d, t); },
                                            &warnings);
    if (!quiet) bar.finish();
    for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());

    namespace fs = std::filesystem;
    // Folders are created as OpenSim's tool creates them, before anything is written.
    if (const fs::path dir = fs::path(setup.outputMotionFile).parent_path(); !dir.empty()) fs::create_directories(dir);
    writeTable(setup.outputMotionFile, makeCoordinatesTable(model, result.time, result.q));
    const std::string prefix = setup.toolName.empty() ? fs::path(setup.outputMotionFile).stem().string() : setup.toolName;
    const fs::path results = setup.resultsDirectory.empty() ? fs::path(setup.outputMotionFile).parent_path() : fs::path(setup.resultsDirectory);
    if ((setup.reportErrors || setup.reportMarkerLocations) && !results.empty()) fs::create_directories(results);
    std::vector<std::string> written = {setup.outputMotionFile};
    if (setup.reportErrors) {
        written.push_back((results / (prefix + "_ik_marker_errors.sto")).string());
        writeTable(written.back(), makeMarkerErrorsTable(result));
    }
    if (setup.reportMarkerLocations) {
        written.push_back((results / (prefix + "_ik_model_marker_locations.sto")).string());
        writeTable(written.back(), makeMarkerLocationsTable(result));
    }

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
    if (invalid > 0) {
        std::printf("INVALID: %d frame(s) with fewer than %d markers, too few to determine the model (valid = 0 in the marker "
                    "errors; their poses are the solver's guess):",
                    invalid, result.minMarkers);
        for (int f = 0, shown = 0; f < nf && shown < 10; ++f)
            if (result.markersUsed[f] < result.minMarkers) std::printf(" t=%.3f", result.time[f]), ++shown;
        std::printf("%s\n", invalid > 10 ? " ..." : "");
    }
    if (unconverged > 0) {
        std::printf("NOT CONVERGED: %d frame(s):", unconverged);
        for (int f = 0, shown = 0; f < nf && shown < 10; ++f)
            if (!result.converged[f]) std::printf(" t=%.3f", result.time[f]), ++shown;
        std::printf("\n");
    }
    for (const auto& w : written) std::printf("wrote %s\n", w.c_str());
    return unconverged > 0 ? 3 : 0;
}

}  // namespace rtmsk::cli
