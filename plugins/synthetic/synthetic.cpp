// synthetic driver: a gait-like trial generated frame by frame from a model
// (by default the project's own demo model): known joint angles, the markers
// they place, and Gaussian marker noise. Endless unless duration is given.
// Options: model=<osim> (required), rate=<Hz, 100>, duration=<s, 0 = endless>,
// speed=<factor, 1; 0 = as fast as possible>, noise_mm=<1.0>, seed=<1>,
// plates=<0>: that many force plates sharing one known load equally (a
// vertical force of 700 N +- 30 % at 1 Hz, at a fixed point), so that any
// number of plates must give the same joint moments as one.
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "multibody/kinematics.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "synthetic/synthetic_gait.hpp"
#include "rtmsk/driver_sdk.hpp"
#include "rtmsk/driver_pacing.hpp"

namespace {

class Synthetic final : public rtmsk::plugins::DriverBase {
public:
    void configure(const std::string& key, const std::string& value) override {
        using rtmsk::plugins::parseIntegerOption;
        using rtmsk::plugins::parseNumberOption;
        if (key == "model") modelFile_ = value;
        else if (key == "rate") rate_ = parseNumberOption(key, value, 1e-3, 1e6);
        else if (key == "duration") duration_ = parseNumberOption(key, value, 0, 1e9);
        else if (key == "speed") pacer_.setSpeed(parseNumberOption(key, value, 0, 1e6));
        else if (key == "noise_mm") gait_.noiseStdDev = parseNumberOption(key, value, 0, 1e4) * 1e-3;
        else if (key == "seed") gait_.seed = static_cast<unsigned>(parseIntegerOption(key, value, 0, 0xffffffffLL));
        else if (key == "plates") numPlates_ = static_cast<std::uint32_t>(parseIntegerOption(key, value, 0, 64));
        else throw std::invalid_argument("unknown option '" + key + "' (known: model, rate, duration, speed, noise_mm, seed, plates)");
    }

    void start(rtmsk_driver_info& info) override {
        if (modelFile_.empty()) throw std::invalid_argument("option 'model' is required");
        model_ = rtmsk::loadOsimModel(modelFile_);
        kin_ = std::make_unique<rtmsk::KinematicsData>(model_);
        names_.clear();
        for (const auto& m : model_.markers) names_.push_back(m.name.c_str());
        markers_.resize(model_.markers.size() * 3);
        q_.resize(model_.getNumCoordinates());
        rng_.seed(gait_.seed);
        info.num_markers = static_cast<std::uint32_t>(names_.size());
        info.marker_names = names_.data();
        info.num_plates = numPlates_;
        plates_.assign(9 * numPlates_, 0.0);
        info.nominal_rate_hz = rate_;
        frame_ = 0;
        pacer_.restart();
    }

    int read(rtmsk_driver_sample& s, std::int64_t timeoutNs) override {
        const double t = static_cast<double>(frame_) / rate_;
        if (duration_ > 0 && t > duration_) return RTMSK_READ_END;
        if (!pacer_.waitFor(t, timeoutNs)) return RTMSK_READ_TIMEOUT;
        rtmsk::calcSyntheticGaitPose(model_, gait_, t, q_);
        rtmsk::calcPositionKinematics(model_, *kin_, q_, false);
        std::normal_distribution<double> noise(0.0, gait_.noiseStdDev);
        for (std::size_t i = 0; i < model_.markers.size(); ++i) {
            const Eigen::Vector3d p = rtmsk::calcMarkerLocation(model_, *kin_, static_cast<int>(i));
            for (int a = 0; a < 3; ++a) markers_[3 * i + static_cast<std::size_t>(a)] = p[a] + (gait_.noiseStdDev > 0 ? noise(rng_) : 0.0);
        }
        s.frame_number = frame_++;
        s.device_time_s = t;
        s.markers = markers_.data();
        const double share = 700.0 * (1.0 + 0.3 * std::sin(2 * M_PI * t)) / std::max<std::uint32_t>(numPlates_, 1);
        for (std::uint32_t p = 0; p < numPlates_; ++p) {
            double* plate = plates_.data() + 9 * p;
            plate[1] = share;                            // force, ground y (up)
            plate[3] = 0.2, plate[4] = 0.0, plate[5] = 0.1;  // point, m; zero torque
        }
        s.plates = plates_.data();
        return RTMSK_READ_SAMPLE;
    }

private:
    std::string modelFile_;
    double rate_ = 100, duration_ = 0;
    rtmsk::SyntheticGaitOptions gait_;
    rtmsk::plugins::Pacer pacer_;
    rtmsk::Model model_;
    std::unique_ptr<rtmsk::KinematicsData> kin_;
    std::vector<const char*> names_;
    std::vector<double> markers_;
    Eigen::VectorXd q_;
    std::mt19937 rng_;
    std::uint64_t frame_ = 0;
    std::uint32_t numPlates_ = 0;
    std::vector<double> plates_;
};

}  // namespace

RTMSK_EXPORT_DRIVER(Synthetic, "synthetic", "1.0")
