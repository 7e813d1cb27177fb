// rtmsk demo: the embedded default. The whole real-time pipeline (acquisition,
// IK workers, sequencer, filter, inverse dynamics, recorder, each its own
// process over shared memory) runs on the project's own lower-limb model with
// the synthetic driver, which needs no file. The true joint angles are known,
// so the demo ends by reporting how well the pipeline recovered them.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "cli.hpp"
#include "common/error.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "synthetic/synthetic_gait.hpp"
#include "io/table_io.hpp"
#include "parsers/xml_util.hpp"
#include "pipeline/config.hpp"
#include "pipeline/supervisor.hpp"

namespace rtmsk::cli {

int runDemo(const Flags& flags) {
    auto number = [&](const std::string& key, double fallback) {
        if (!flags.has(key)) return fallback;
        double v;
        if (!text::parseDoubleToken(flags.get(key), v) || !(v > 0)) throw Error("--" + key + " needs a positive number");
        return v;
    };
    const double seconds = number("seconds", 5.0), noiseMm = number("noise-mm", 1.0);
    const int workers = static_cast<int>(number("workers", 2));
    const std::string outDir = std::filesystem::absolute(flags.get("out-dir", "rtmsk-demo")).string();
    const std::string model = getModelsDir() + "/rtmsk_demo.osim";
    std::filesystem::create_directories(outDir);
    const std::string config = outDir + "/pipeline.toml";
    {
        std::ofstream f(config);
        f << "# Written by rtmsk demo: the whole pipeline on the embedded model and the synthetic driver.\n"
          << "instance = \"" << flags.get("instance", "rtmsk") << "\"\n[model]\nfile = \"" << model << "\"\n[ik]\nworkers = " << workers
          << "\naccuracy = 1e-5\n[driver]\nplugin = \"" << getPluginDir() << "/rtmsk_driver_synthetic.so\"\n[driver.options]\nmodel = \""
          << model << "\"\nrate = \"100\"\nduration = \"" << seconds << "\"\nspeed = \"1\"\nnoise_mm = \"" << noiseMm
          << "\"\n[filter]\ncutoff_hz = 6\n[output]\ndirectory = \"" << outDir << "\"\n";
    }
    std::printf("rtmsk demo: %.1f s of synthetic gait at 100 Hz (real time), %d IK worker(s), marker noise %.1f mm\n", seconds, workers, noiseMm);
    std::printf("            model %s\n            config %s\n", model.c_str(), config.c_str());
    std::fflush(stdout);
    const pipeline::RunSummary summary = pipeline::runPipeline(readConfig(config));
    if (summary.exitCode != 0) return summary.exitCode;

    // How close the pipeline's IK came to the angles the markers were made from.
    const Model m = loadOsimModel(model);
    const Table ik = readTable(outDir + "/ik.mot");
    SyntheticGaitOptions gait;
    Eigen::VectorXd truth(m.getNumCoordinates());
    double sumSq = 0, worst = 0;
    int n = 0;
    for (int r = 0; r < ik.time.size(); ++r) {
        calcSyntheticGaitPose(m, gait, ik.time[r], truth);
        for (int c = 0; c < m.getNumCoordinates(); ++c) {
            if (m.coordinates[c].motionType != MotionType::Rotational) continue;
            const double d = ik.data(r, ik.requireColumn(m.coordinates[c].name, "ik.mot")) - truth[c] * 180 / M_PI;
            sumSq += d * d;
            worst = std::max(worst, std::abs(d));
            ++n;
        }
    }
    std::printf("\njoint angles recovered from %.1f mm-noise markers: RMS error %.2f deg, worst %.2f deg over %d samples\n", noiseMm,
                std::sqrt(sumSq / std::max(n, 1)), worst, n);
    return 0;
}

}  // namespace rtmsk::cli
