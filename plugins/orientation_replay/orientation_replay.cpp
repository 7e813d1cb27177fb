// orientation-replay driver: an OpenSense orientation file (DataType=
// Quaternion .sto, cells w,x,y,z per sensor) delivered as ABI 1.2
// orientations at the file's own rate, in the file's convention (R_WS: the
// sensor in the sensors' world frame). No markers, no plates.
// Options: file=<quaternion .sto> (required), speed=<factor, 0 = as fast as
// possible; default 1 = the file's real rate>, loop=<0|1>, max_frames=<stop
// after this many frames, 0 = no limit>, start_time / end_time=<s: only the
// rows between, as an IMU IK setup's time_range>.
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/table_io.hpp"
#include "rtmsk/driver_pacing.hpp"
#include "rtmsk/driver_sdk.hpp"

namespace {

class OrientationReplay final : public rtmsk::plugins::DriverBase {
public:
    void configure(const std::string& key, const std::string& value) override {
        if (key == "file") file_ = value;
        else if (key == "start_time") start_ = rtmsk::plugins::parseNumberOption(key, value, -1e9, 1e9);
        else if (key == "end_time") end_ = rtmsk::plugins::parseNumberOption(key, value, -1e9, 1e9);
        else if (schedule_.configure(key, value)) return;
        else throw std::invalid_argument("unknown option '" + key + "' (known: file, start_time, end_time, speed, loop, max_frames)");
    }

    void start(rtmsk_driver_info& info) override {
        if (file_.empty()) throw std::invalid_argument("option 'file' is required");
        table_ = rtmsk::readQuaternionTable(file_);
        rows_.clear();
        for (Eigen::Index i = 0; i < table_.table.time.size(); ++i)
            if (table_.table.time[i] >= start_ && table_.table.time[i] <= end_) rows_.push_back(i);
        if (rows_.empty()) throw std::invalid_argument(file_ + ": no row between start_time and end_time");
        names_.clear();
        for (const auto& n : table_.table.labels) names_.push_back(n.c_str());
        values_.assign(4 * names_.size(), 0.0);
        const auto n = static_cast<int>(rows_.size());
        const double span = table_.table.time[rows_.back()] - table_.table.time[rows_.front()];
        const double rate = n > 1 && span > 0 ? (n - 1) / span : 100.0;
        info.num_markers = 0;
        info.marker_names = nullptr;
        info.num_plates = 0;
        info.nominal_rate_hz = rate;
        info.num_orientations = static_cast<std::uint32_t>(names_.size());
        info.orientation_names = names_.data();
        schedule_.restart(n, span + 1.0 / rate);
    }

    int read(rtmsk_driver_sample& s, std::int64_t timeoutNs) override {
        const int f = schedule_.next([this](int i) { return table_.table.time[rows_[static_cast<std::size_t>(i)]]; }, timeoutNs);
        if (f < 0) return rtmsk::plugins::ReplaySchedule::toReadResult(f);
        for (std::size_t k = 0; k < names_.size(); ++k) {
            const Eigen::Quaterniond& q = table_.at(rows_[static_cast<std::size_t>(f)], k);
            values_[4 * k] = q.w(), values_[4 * k + 1] = q.x(), values_[4 * k + 2] = q.y(), values_[4 * k + 3] = q.z();
        }
        schedule_.fillSample(s, {}, {}, values_);
        return RTMSK_READ_SAMPLE;
    }

private:
    std::string file_;
    double start_ = -std::numeric_limits<double>::infinity(), end_ = std::numeric_limits<double>::infinity();
    rtmsk::plugins::ReplaySchedule schedule_;
    rtmsk::QuaternionTable table_;
    std::vector<Eigen::Index> rows_;
    std::vector<const char*> names_;
    std::vector<double> values_;
};

}  // namespace

RTMSK_EXPORT_DRIVER(OrientationReplay, "orientation-replay", "1.0")
