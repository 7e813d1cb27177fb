// file-replay driver: TRC markers plus, optionally, force-plate data through an
// OpenSim ExternalLoads XML (each ExternalForce becomes one plate). The loads
// are interpolated at each marker frame's time with the same natural cubic
// spline OpenSim uses, so plate and marker samples are aligned by time stamp.
// The frames between two marker frames are also delivered at the loads
// file's own rate, ending at the marker frame's time (ABI 1.4's plate
// samples), so a contact is timed to one of its samples.
// Options: trc=<file> (required), external_loads=<xml>, speed=<factor, 0 = as
// fast as possible; default 1 = the file's real rate>, loop=<0|1>,
// max_frames=<stop after this many frames, 0 = no limit>.
#include <algorithm>
#include <cmath>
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
            const rtmsk::Table data = rtmsk::readTable(spec.dataFile);
            loads_ = std::make_unique<rtmsk::ExternalLoads>(nullptr, spec, data);
            plates_.resize(static_cast<std::size_t>(9 * loads_->getNumLoads()));
            // The loads' own sample interval: the smallest between rows (a resampled or uneven file: its finest).
            loadInterval_ = 0;
            for (Eigen::Index k = 1; k < data.time.size(); ++k)
                if (const double d = data.time[k] - data.time[k - 1]; d > 0 && (loadInterval_ == 0 || d < loadInterval_)) loadInterval_ = d;
            plateSamples_.assign(plates_.size() * RTMSK_MAX_PLATE_SAMPLES, 0.0);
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
        if (loads_) fillPlates(t, plates_.data());
        schedule_.fillSample(s, markers_, plates_);
        if (loads_ && loadInterval_ > 0 && RTMSK_SAMPLE_HAS(s, plate_samples)) {
            // The loads' samples after the previous marker frame up to this one (the first frame, or after a loop's jump back: its own alone).
            const double since = f > 0 ? t - trc_.time[f - 1] : 0;
            const long count = std::clamp<long>(std::lround(since / loadInterval_), 1, RTMSK_MAX_PLATE_SAMPLES);
            for (long k = 0; k < count; ++k) fillPlates(t - static_cast<double>(count - 1 - k) * loadInterval_, &plateSamples_[plates_.size() * static_cast<std::size_t>(k)]);
            s.plate_sample_count = static_cast<std::uint32_t>(count);
            s.plate_sample_interval_s = loadInterval_;
            s.plate_samples = plateSamples_.data();
        }
        return RTMSK_READ_SAMPLE;
    }

private:
    // Every plate's load at time t, as the ABI's 9 values each.
    void fillPlates(double t, double* out) {
        loads_->calcLoads(t, applied_);
        for (std::size_t p = 0; p < applied_.size(); ++p)
            for (int a = 0; a < 3; ++a) {
                out[9 * p + a] = applied_[p].force[a];
                out[9 * p + 3 + a] = applied_[p].point[a];
                out[9 * p + 6 + a] = applied_[p].torque[a];
            }
    }

    std::string trcFile_, loadsFile_;
    rtmsk::plugins::ReplaySchedule schedule_;
    rtmsk::MarkerTrajectories trc_;
    std::unique_ptr<rtmsk::ExternalLoads> loads_;
    std::vector<rtmsk::AppliedLoad> applied_;
    std::vector<const char*> names_;
    std::vector<double> markers_, plates_, plateSamples_;
    double loadInterval_ = 0;  // s between the loads file's rows
};

}  // namespace

RTMSK_EXPORT_DRIVER(FileReplay, "file-replay", "1.0")
