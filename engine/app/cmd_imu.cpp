// rtmsk imu place: OpenSense's IMUPlacer from its setup file.
#include <cmath>
#include <cstdio>

#include "cli.hpp"
#include "common/error.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "tools/imu_tool.hpp"

namespace rtmsk::cli {

namespace {

int runImuPlace(int argc, char** argv) {
    const Flags flags = parseFlags(argc, argv, {"setup", "model", "orientations", "output"}, {"quiet"});
    if (!flags.has("setup")) throw Error("give --setup <imuPlacer.xml> (an OpenSense IMUPlacer setup)");
    ImuPlacerSetup setup = readImuPlacerSetup(flags.get("setup"));
    if (flags.has("model")) setup.modelFile = flags.get("model");
    if (flags.has("orientations")) setup.orientationsFile = flags.get("orientations");
    if (flags.has("output")) setup.outputModelFile = flags.get("output");
    if (setup.modelFile.empty()) throw Error(setup.setupFile + " names no <model_file>; give --model");
    LoadReport report;
    const Model model = loadOsimModel(setup.modelFile, &report);
    const ImuPlacerResult r = runImuPlacer(model, setup);
    if (!setup.baseImuLabel.empty())
        std::printf("heading correction %.4f deg about ground Y (base %s, axis %s)\n", r.headingCorrection * 180 / M_PI, setup.baseImuLabel.c_str(),
                    setup.baseHeadingAxis.c_str());
    if (!flags.has("quiet"))
        for (const auto& imu : r.imus) {
            const Eigen::AngleAxisd aa(imu.X_BS.R);
            std::printf("  %-14s on %-10s at (%.4f %.4f %.4f) m, %.2f deg from the body's axes\n", imu.name.c_str(),
                        model.bodies[static_cast<std::size_t>(imu.body)].name.c_str(), imu.X_BS.p.x(), imu.X_BS.p.y(), imu.X_BS.p.z(),
                        aa.angle() * 180 / M_PI);
        }
    for (const auto& u : r.unmatched) std::fprintf(stderr, "warning: column '%s' names no body of the model (<body>_imu); not placed\n", u.c_str());
    if (setup.outputModelFile.empty()) {
        std::fprintf(stderr, "warning: no output_model_file in the setup and no --output: nothing written\n");
        return 0;
    }
    writeCalibratedModel(setup.modelFile, r.imus, model, setup.outputModelFile);
    std::printf("placed %zu IMUs; wrote %s\n", r.imus.size(), setup.outputModelFile.c_str());
    return 0;
}

}  // namespace

int runImu(int argc, char** argv) {
    if (argc < 1) throw Error("give a subcommand: rtmsk imu place --setup <imuPlacer.xml>");
    const std::string sub = argv[0];
    if (sub == "place") return runImuPlace(argc - 1, argv + 1);
    throw Error("unknown subcommand 'imu " + sub + "'; use: rtmsk imu place --setup <imuPlacer.xml>");
}

}  // namespace rtmsk::cli
