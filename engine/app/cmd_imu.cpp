// rtmsk imu place: OpenSense's IMUPlacer from its setup file.
#include <cmath>
#include <cstdio>

#include "cli.hpp"
#include "common/error.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "tools/imu_tool.hpp"

namespace rtmsk::cli {

namespace {

int runImuPlace(const Flags& flags) {
    if (!flags.has("setup")) throw Error("give --setup <imuPlacer.xml> (an OpenSense IMUPlacer setup)");
    ImuPlacerSetup setup = readImuPlacerSetup(flags.get("setup"));
    if (flags.has("model")) setup.modelFile = flags.get("model");
    if (flags.has("orientations")) setup.orientationsFile = flags.get("orientations");
    if (flags.has("output")) setup.outputModelFile = flags.get("output");
    const bool quiet = flags.has("quiet");
    const ImuPlaceToolRun run = runImuPlaceTool(setup);
    const Model& model = run.model;
    const ImuPlacerResult& r = run.placed;
    if (!setup.baseImuLabel.empty())
        std::printf("heading correction %.4f deg about ground Y (base %s, axis %s)\n", r.headingCorrection * 180 / M_PI, setup.baseImuLabel.c_str(),
                    setup.baseHeadingAxis.c_str());
    if (!quiet)
        for (const auto& imu : r.imus) {
            const Eigen::AngleAxisd aa(imu.X_BS.R);
            std::printf("  %-14s on %-10s at (%.4f %.4f %.4f) m, %.2f deg from the body's axes\n", imu.name.c_str(),
                        model.bodies[static_cast<std::size_t>(imu.body)].name.c_str(), imu.X_BS.p.x(), imu.X_BS.p.y(), imu.X_BS.p.z(),
                        aa.angle() * 180 / M_PI);
        }
    printWarnings(run.warnings, quiet);
    if (setup.outputModelFile.empty())
        std::fprintf(stderr, "no output_model_file in the setup and no --output: the calibrated model is %s\n", getCalibratedModelFile(setup).c_str());
    for (const std::string& w : writeImuPlaceOutputs(run, setup)) std::printf("placed %zu IMUs; wrote %s\n", r.imus.size(), w.c_str());
    return 0;
}

}  // namespace

int runImu(const Flags& flags) {
    const std::string sub = flags.getOperand(0);
    if (sub == "place") return runImuPlace(flags);
    throw Error("unknown subcommand 'imu " + sub + "'; use: rtmsk imu place --setup <imuPlacer.xml>");
}

}  // namespace rtmsk::cli
