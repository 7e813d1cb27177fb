// rtmsk demo: the embedded default. Loads the project's own lower-limb model,
// makes a synthetic gait trial from it (true joint angles known, 1 mm marker
// noise), solves IK frame by frame and reports speed and accuracy.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "cli.hpp"
#include "core/error.hpp"
#include "core/ik_trial.hpp"
#include "core/osim_loader.hpp"
#include "core/synthetic_gait.hpp"
#include "core/xml_util.hpp"

namespace rtmsk::cli {

int runDemo(int argc, char** argv) {
    const Flags flags = parseFlags(argc, argv, {"model", "out-dir", "seconds", "noise-mm"}, {"quiet"});
    const std::string modelFile = flags.get("model", std::string(RTMSK_MODELS_DIR) + "/rtmsk_demo.osim");
    const std::string outDir = flags.get("out-dir", "rtmsk-demo");
    SyntheticGaitOptions gait;
    auto number = [&](const std::string& key, double fallback) {
        if (!flags.has(key)) return fallback;
        double v;
        if (!xml::parseDoubleToken(flags.get(key), v) || !(v >= 0)) throw Error("--" + key + " needs a non-negative number");
        return v;
    };
    gait.duration = number("seconds", 10.0);
    gait.noiseStdDev = number("noise-mm", 1.0) * 1e-3;

    LoadReport report;
    const Model model = loadOsimModel(modelFile, &report);
    for (const auto& w : report.warnings) std::fprintf(stderr, "%s\n", w.c_str());
    std::printf("rtmsk demo: model '%s' (%s): %zu bodies, %d coordinates, %zu markers\n", model.name.c_str(), modelFile.c_str(),
                model.bodies.size() - 1, model.getNumCoordinates(), model.markers.size());
    const SyntheticTrial trial = makeSyntheticGait(model, gait);
    std::printf("synthetic gait: %.1f s at %.0f Hz, %.1f strides/s, %.1f m/s, marker noise %.1f mm (1 SD)\n", gait.duration, gait.rate,
                gait.strideHz, gait.speed, gait.noiseStdDev * 1e3);

    ProgressBar bar("ik");
    const IkTrialResult r = runIkTrial(model, trial.markers, IkTrialOptions{},
                                       flags.has("quiet") ? ProgressCallback{} : [&](int d, int t) { bar.update(d, t); });
    if (!flags.has("quiet")) bar.finish();

    std::filesystem::create_directories(outDir);
    const std::string out = (std::filesystem::path(outDir) / "rtmsk_demo_ik.mot").string();
    writeTable(out, makeCoordinatesTable(model, r.time, r.q));
    writeTable((std::filesystem::path(outDir) / "rtmsk_demo_true.mot").string(), makeCoordinatesTable(model, r.time, trial.qTrue));

    std::printf("\n%-20s %14s %14s\n", "coordinate", "RMS error", "range");
    double worstRotation = 0;
    for (int c = 0; c < model.getNumCoordinates(); ++c) {
        const bool rot = model.coordinates[c].motionType == MotionType::Rotational;
        const double scale = rot ? 180.0 / M_PI : 1e3;
        const double rms = std::sqrt((r.q.col(c) - trial.qTrue.col(c)).squaredNorm() / r.getNumFrames()) * scale;
        const double range = (trial.qTrue.col(c).maxCoeff() - trial.qTrue.col(c).minCoeff()) * scale;
        if (rot) worstRotation = std::max(worstRotation, rms);
        std::printf("%-20s %10.3f %-3s %10.1f %-3s\n", model.coordinates[c].name.c_str(), rms, rot ? "deg" : "mm", range, rot ? "deg" : "mm");
    }
    const int nf = r.getNumFrames();
    std::printf("\nframes: %d, solve %.0f frames/s on one core (%.1f us/frame), %d not converged\n", nf, nf / r.solveSeconds,
                1e6 * r.solveSeconds / nf, r.countUnconverged());
    std::printf("marker error RMS %.2f mm (noise alone: %.2f mm); worst joint-angle RMS error %.2f deg\n",
                1e3 * r.rmsError.mean(), gait.noiseStdDev * 1e3 * std::sqrt(3.0), worstRotation);
    std::printf("wrote %s (and rtmsk_demo_true.mot, the angles the markers were made from)\n", out.c_str());
    return r.countUnconverged() > 0 ? 3 : 0;
}

}  // namespace rtmsk::cli
