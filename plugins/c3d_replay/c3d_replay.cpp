// c3d-replay driver: markers and force plates from one C3D file.
//
// Markers are converted from POINT:UNITS to metres. Each plate's wrench is
// delivered as the ABI asks, as the load the ground applies to the subject
// (what the file's channels give, read as OpenSim reads them): force, point
// and torque. The point is the centre of pressure while the plate carries more than `min_load_n` newtons
// along its normal, otherwise the plate's centre; the torque is the moment
// about that point, so the wrench is exact either way.
//
// Plate alignment with marker frame k (time k / point rate) is the option
// plate_alignment:
//   nearest  the analog sample taken at the marker frame's time (default);
//   mean     force and moment averaged over the frame's analog samples, the
//            interval [k, k+1) / point rate, then the point and torque.
// Every analog sample since the previous frame, up to the one at the frame's
// time, is also delivered as the plates' samples (ABI 1.4), so a contact is
// timed to one analog sample.
//
// Options: file=<c3d> (required), axes=<three signed lab axes giving the
// model's x, y, z, e.g. "x,z,-y" for a Z-up lab and a Y-up model; default
// "x,y,z">, plate_alignment=nearest|mean, min_load_n=<default 20>, and the
// replay options speed, loop, max_frames.
#include <Eigen/Core>
#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/c3d_io.hpp"
#include "rtmsk/driver_sdk.hpp"
#include "rtmsk/driver_lab.hpp"
#include "rtmsk/driver_pacing.hpp"

namespace {

using rtmsk::plugins::parseAxes;

class C3dReplay final : public rtmsk::plugins::DriverBase {
public:
    void configure(const std::string& key, const std::string& value) override {
        if (key == "file") file_ = value;
        else if (key == "axes") labToModel_ = parseAxes(value);
        else if (key == "plate_alignment") {
            if (value != "nearest" && value != "mean")
                throw std::invalid_argument("plate_alignment='" + value + "': expected nearest or mean");
            averagePlates_ = value == "mean";
        } else if (key == "min_load_n") minLoad_ = rtmsk::plugins::parseNumberOption(key, value, 0, 1e6);
        else if (schedule_.configure(key, value)) return;
        else
            throw std::invalid_argument("unknown option '" + key +
                                        "' (known: file, axes, plate_alignment, min_load_n, speed, loop, max_frames)");
    }

    void start(rtmsk_driver_info& info) override {
        if (file_.empty()) throw std::invalid_argument("option 'file' is required");
        trial_ = rtmsk::readC3d(file_);
        toMetres_ = trial_.getPointUnitsToMetres();
        if (!trial_.plates.empty() && trial_.analogPerFrame <= 0)
            throw std::runtime_error(file_ + ": force platforms are declared but the file has no analog samples");
        names_.clear();
        for (const auto& n : trial_.markerNames) names_.push_back(n.c_str());
        markers_.assign(3 * trial_.markerNames.size(), 0.0);
        plates_.assign(9 * trial_.plates.size(), 0.0);
        info.num_markers = static_cast<std::uint32_t>(trial_.markerNames.size());
        info.marker_names = names_.data();
        info.num_plates = static_cast<std::uint32_t>(trial_.plates.size());
        info.nominal_rate_hz = trial_.pointRate;
        samplesPerFrame_ = std::min<int>(trial_.analogPerFrame, RTMSK_MAX_PLATE_SAMPLES);
        plateSamples_.assign(9 * trial_.plates.size() * static_cast<std::size_t>(std::max(samplesPerFrame_, 0)), 0.0);
        schedule_.restart(trial_.getNumFrames(), trial_.getNumFrames() / trial_.pointRate);
    }

    int read(rtmsk_driver_sample& s, std::int64_t timeoutNs) override {
        const int f = schedule_.next([this](int i) { return trial_.getFrameTime(i); }, timeoutNs);
        if (f < 0) return rtmsk::plugins::ReplaySchedule::toReadResult(f);
        for (std::size_t m = 0; m < trial_.markerNames.size(); ++m) {
            const Eigen::Vector3d lab = trial_.markers.block<1, 3>(f, static_cast<Eigen::Index>(3 * m)).transpose();
            const Eigen::Vector3d model = labToModel_ * lab * toMetres_;  // NaN stays NaN
            for (int a = 0; a < 3; ++a) markers_[3 * m + static_cast<std::size_t>(a)] = model[a];
        }
        for (std::size_t p = 0; p < trial_.plates.size(); ++p) {
            const int first = f * trial_.analogPerFrame;
            fillPlate(p, first, averagePlates_ ? trial_.analogPerFrame : 1, &plates_[9 * p]);
        }
        schedule_.fillSample(s, markers_, plates_);
        if (!trial_.plates.empty() && RTMSK_SAMPLE_HAS(s, plate_samples)) {
            // The analog samples after the previous frame's up to this frame's own (the first frame: its own alone).
            const int count = f == 0 ? 1 : samplesPerFrame_;
            for (int k = 0; k < count; ++k)
                for (std::size_t p = 0; p < trial_.plates.size(); ++p)
                    fillPlate(p, f * trial_.analogPerFrame - (count - 1 - k), 1, &plateSamples_[9 * (static_cast<std::size_t>(k) * trial_.plates.size() + p)]);
            s.plate_sample_count = static_cast<std::uint32_t>(count);
            s.plate_sample_interval_s = 1 / (trial_.pointRate * trial_.analogPerFrame);
            s.plate_samples = plateSamples_.data();
        }
        return RTMSK_READ_SAMPLE;
    }

private:
    // Plate p's load from `count` analog rows from `first` (averaged), as the ABI's 9 values.
    void fillPlate(std::size_t p, int first, int count, double* out) const {
        const rtmsk::C3dForcePlate& plate = trial_.plates[p];
        Eigen::Vector3d force = Eigen::Vector3d::Zero(), momentAtCenter = Eigen::Vector3d::Zero();
        for (int k = 0; k < count; ++k) {
            const rtmsk::C3dPlateSample w = rtmsk::calcPlateSample(plate, trial_.analog.row(first + k));
            force += w.force / count;
            momentAtCenter += w.momentAtCenter / count;
        }
        // All in metres from here: the file's moments are N x point units.
        rtmsk::plugins::PlateMeasurement m{force, momentAtCenter * toMetres_, plate.center * toMetres_, plate.plateToLab.col(2)};
        rtmsk::plugins::calcPlateLoad(m, labToModel_, minLoad_, out);
    }

    std::string file_;
    Eigen::Matrix3d labToModel_ = Eigen::Matrix3d::Identity();
    bool averagePlates_ = false;
    double minLoad_ = 20.0, toMetres_ = 1.0;
    rtmsk::plugins::ReplaySchedule schedule_;
    rtmsk::C3dTrial trial_;
    std::vector<const char*> names_;
    std::vector<double> markers_, plates_, plateSamples_;
    int samplesPerFrame_ = 0;
};

}  // namespace

RTMSK_EXPORT_DRIVER(C3dReplay, "c3d-replay", "1.0")
