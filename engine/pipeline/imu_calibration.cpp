#include "pipeline/imu_calibration.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <vector>

#include "common/error.hpp"
#include "plugins/host/driver_host.hpp"
#include "plugins/host/sample_check.hpp"
#include "shm/clock.hpp"
#include "trial/imu_placement.hpp"

namespace rtmsk::pipeline {

using shm::monotonicNanos;

std::string calibrateImus(const PipelineConfig& c, const Model& model, bool quiet) {
    plugins::DriverHost driver(c.driver.plugin);
    for (const auto& [k, v] : c.driver.options) driver.configure(k, v);
    const rtmsk_driver_info& info = driver.start();
    const std::vector<std::string> sensors = driver.getOrientationNames();
    if (sensors.empty()) throw Error(c.file + ": 'imu.calibrate_frames': driver plugin " + c.driver.plugin + " delivers no orientations");
    plugins::SampleCheck check(info.num_markers, info.num_plates, info.num_orientations);
    std::vector<std::vector<Eigen::Quaterniond>> samples(sensors.size());
    rtmsk_driver_sample sample{};
    int frames = 0;
    const std::uint64_t deadline = monotonicNanos() + static_cast<std::uint64_t>(1e9 * (10.0 + c.imu.calibrateFrames / std::max(1.0, info.nominal_rate_hz)));
    while (frames < c.imu.calibrateFrames) {
        if (monotonicNanos() > deadline)
            throw Error(c.file + ": 'imu.calibrate_frames': only " + std::to_string(frames) + " of " + std::to_string(c.imu.calibrateFrames) +
                        " static samples arrived from " + c.driver.plugin);
        const int rc = driver.read(sample, 100'000'000);
        if (rc == RTMSK_READ_END) break;
        if (rc != RTMSK_READ_SAMPLE || !check.accept(sample)) continue;
        for (std::size_t k = 0; k < sensors.size(); ++k) {
            const double* q = check.getOrientations() + 4 * k;
            if (!std::isnan(q[0])) samples[k].emplace_back(q[0], q[1], q[2], q[3]);
        }
        ++frames;
    }
    driver.stop();
    if (frames == 0) throw Error(c.file + ": 'imu.calibrate_frames': the driver delivered no sample to calibrate from");
    const Eigen::Matrix3d R_GW = makeSensorToOpenSim({c.imu.sensorToOpenSim[0], c.imu.sensorToOpenSim[1], c.imu.sensorToOpenSim[2]});
    std::vector<Eigen::Matrix3d> mean(sensors.size(), Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN()));
    std::string spreads;
    double worst = 0;
    for (std::size_t k = 0; k < sensors.size(); ++k) {
        if (samples[k].empty()) continue;  // placeImus names a sensor it needs without data
        double spread = 0;
        mean[k] = R_GW * calcQuaternionMean(samples[k], &spread).toRotationMatrix();
        worst = std::max(worst, spread);
        char item[96];
        std::snprintf(item, sizeof item, " %s %.2f", sensors[k].c_str(), spread * 180 / M_PI);
        spreads += item;
    }
    const ImuPlacerResult placed = placeImus(model, sensors, mean, c.imu.baseImu, c.imu.headingAxis);
    const std::string file = (std::filesystem::path(c.output.directory) / "calibrated_model.osim").string();
    writeCalibratedModel(c.model.file, placed.imus, model, file);
    if (!quiet) {
        std::fprintf(stderr, "rtmsk run: IMU calibration from %d static samples: %zu IMUs placed", frames, placed.imus.size());
        if (!c.imu.baseImu.empty()) std::fprintf(stderr, ", heading correction %.2f deg", placed.headingCorrection * 180 / M_PI);
        std::fprintf(stderr, "; spread (largest angle from each sensor's mean, deg):%s; wrote %s\n", spreads.c_str(), file.c_str());
        if (worst > 5 * M_PI / 180)
            std::fprintf(stderr, "rtmsk run: warning: an IMU moved %.1f deg during the static phase; the calibration may be poor\n", worst * 180 / M_PI);
    }
    return file;
}

}  // namespace rtmsk::pipeline
