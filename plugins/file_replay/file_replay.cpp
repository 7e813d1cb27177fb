// file-replay driver: TRC markers plus, optionally, force-plate data through an
// OpenSim ExternalLoads XML (each ExternalForce becomes one plate). The loads
// are interpolated at each marker frame's time with the same natural cubic
// spline OpenSim uses, so plate and marker samples are aligned by time stamp.
// Options: trc=<file> (required), external_loads=<xml>, speed=<factor, 0 = as
// fast as possible; default 1 = the file's real rate>, loop=<0|1>,
// max_frames=<stop after this many frames, 0 = no limit>.
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/external_loads.hpp"
#include "core/trc_io.hpp"
#include "driver_sdk.hpp"
#include "pacing.hpp"

namespace {

class FileReplay final : public rtmsk::plugins::DriverBase {
public:
    void configure(const std::string& key, const std::string& value) override {
        if (key == "trc") trcFile_ = value;
        else if (key == "external_loads") loadsFile_ = value;
        else if (key == "speed") pacer_.setSpeed(std::stod(value));
        else if (key == "loop") loop_ = value == "1" || value == "true";
        else if (key == "max_frames") maxFrames_ = std::stoll(value);
        else throw std::invalid_argument("unknown option '" + key + "' (known: trc, external_loads, speed, loop, max_frames)");
    }

    void start(rtmsk_driver_info& info) override {
        if (trcFile_.empty()) throw std::invalid_argument("option 'trc' is required");
        trc_ = rtmsk::readTrc(trcFile_);
        names_.clear();
        for (const auto& n : trc_.names) names_.push_back(n.c_str());
        if (!loadsFile_.empty()) {
            const auto spec = rtmsk::readExternalLoads(loadsFile_);
            loads_ = std::make_unique<rtmsk::ExternalLoads>(nullptr, spec, rtmsk::readTable(spec.dataFile));
            plates_.resize(static_cast<std::size_t>(9 * loads_->getNumLoads()));
        }
        markers_.resize(trc_.names.size() * 3);
        info.num_markers = static_cast<std::uint32_t>(trc_.names.size());
        info.marker_names = names_.data();
        info.num_plates = loads_ ? static_cast<std::uint32_t>(loads_->getNumLoads()) : 0;
        info.nominal_rate_hz = trc_.dataRate;
        next_ = 0;
        delivered_ = 0;
        pacer_.restart();
    }

    int read(rtmsk_driver_sample& s, std::int64_t timeoutNs) override {
        if (maxFrames_ > 0 && delivered_ >= maxFrames_) return RTMSK_READ_END;
        if (next_ >= trc_.getNumFrames()) {
            if (!loop_) return RTMSK_READ_END;
            next_ = 0;
            ++laps_;
            pacer_.restart();
        }
        const double t = trc_.time[next_];
        if (!pacer_.waitFor(t, timeoutNs)) return RTMSK_READ_TIMEOUT;
        for (std::size_t k = 0; k < markers_.size(); ++k) markers_[k] = trc_.xyz(next_, static_cast<Eigen::Index>(k));
        if (loads_) {
            loads_->calcLoads(t, applied_);
            for (std::size_t p = 0; p < applied_.size(); ++p)
                for (int a = 0; a < 3; ++a) {
                    plates_[9 * p + a] = applied_[p].force[a];
                    plates_[9 * p + 3 + a] = applied_[p].point[a];
                    plates_[9 * p + 6 + a] = applied_[p].torque[a];
                }
        }
        s.frame_number = static_cast<std::uint64_t>(laps_) * static_cast<std::uint64_t>(trc_.getNumFrames()) + static_cast<std::uint64_t>(next_);
        s.device_time_s = t + laps_ * (trc_.time[trc_.getNumFrames() - 1] - trc_.time[0] + 1.0 / std::max(1.0, trc_.dataRate));
        s.markers = markers_.data();
        s.plates = plates_.empty() ? nullptr : plates_.data();
        ++next_;
        ++delivered_;
        return RTMSK_READ_SAMPLE;
    }

private:
    std::string trcFile_, loadsFile_;
    bool loop_ = false;
    long long maxFrames_ = 0, delivered_ = 0;
    rtmsk::plugins::Pacer pacer_;
    rtmsk::MarkerTrajectories trc_;
    std::unique_ptr<rtmsk::ExternalLoads> loads_;
    std::vector<rtmsk::AppliedLoad> applied_;
    std::vector<const char*> names_;
    std::vector<double> markers_, plates_;
    int next_ = 0, laps_ = 0;
};

}  // namespace

RTMSK_EXPORT_DRIVER(FileReplay, "file-replay", "1.0")
