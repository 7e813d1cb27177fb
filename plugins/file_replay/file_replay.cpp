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

#include "trial/external_loads.hpp"
#include "io/trc_io.hpp"
#include "rtmsk/driver_sdk.hpp"
#include "rtmsk/driver_pacing.hpp"

namespace {

class FileReplay final : public rtmsk::plugins::DriverBase {
public:
    void configure(const std::string& key, const std::string& value) override {
        if (key == "trc") trcFile_ = value;
        else if (key == "external_loads") loadsFile_ = value;
        else if (schedule_.configure(key, value)) return;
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
        const int n = trc_.getNumFrames();
        schedule_.restart(n, n ? trc_.time[n - 1] - trc_.time[0] + 1.0 / std::max(1.0, trc_.dataRate) : 0.0);
    }

    int read(rtmsk_driver_sample& s, std::int64_t timeoutNs) override {
        const int f = schedule_.next([this](int i) { return trc_.time[i]; }, timeoutNs);
        if (f < 0) return rtmsk::plugins::ReplaySchedule::toReadResult(f);
        const double t = trc_.time[f];
        for (std::size_t k = 0; k < markers_.size(); ++k) markers_[k] = trc_.xyz(f, static_cast<Eigen::Index>(k));
        if (loads_) {
            loads_->calcLoads(t, applied_);
            for (std::size_t p = 0; p < applied_.size(); ++p)
                for (int a = 0; a < 3; ++a) {
                    plates_[9 * p + a] = applied_[p].force[a];
                    plates_[9 * p + 3 + a] = applied_[p].point[a];
                    plates_[9 * p + 6 + a] = applied_[p].torque[a];
                }
        }
        schedule_.fillSample(s, markers_, plates_);
        return RTMSK_READ_SAMPLE;
    }

private:
    std::string trcFile_, loadsFile_;
    rtmsk::plugins::ReplaySchedule schedule_;
    rtmsk::MarkerTrajectories trc_;
    std::unique_ptr<rtmsk::ExternalLoads> loads_;
    std::vector<rtmsk::AppliedLoad> applied_;
    std::vector<const char*> names_;
    std::vector<double> markers_, plates_;
};

}  // namespace

RTMSK_EXPORT_DRIVER(FileReplay, "file-replay", "1.0")
