// A driver that misbehaves on purpose, for the reliability tests: it replays
// through a real driver (option inner=<plugin.so>, every other option but
// the fault_* ones passed to it) and corrupts what that driver delivers.
//   fault=null_markers|null_plates|nan_time|time_back|inf_marker|absurd_marker|
//         jump_marker|nan_plate|hang
//   fault_from=<sample index, 20>  fault_samples=<how many, 5>  fault_marker=<driver marker, 0>
// hang: read() never returns from fault_from on.
#include <dlfcn.h>
#include <unistd.h>

#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "rtmsk/driver_sdk.hpp"

namespace {

class Hostile final : public rtmsk::plugins::DriverBase {
public:
    ~Hostile() override {
        if (inner_ && instance_) inner_->close(instance_);
        if (library_) dlclose(library_);
    }
    void configure(const std::string& key, const std::string& value) override {
        using rtmsk::plugins::parseIntegerOption;
        if (key == "inner") {
            library_ = dlopen(value.c_str(), RTLD_NOW | RTLD_LOCAL);
            if (!library_) throw std::invalid_argument(std::string("inner: ") + dlerror());
            inner_ = reinterpret_cast<rtmsk_driver_entry_fn>(dlsym(library_, RTMSK_DRIVER_ENTRY_SYMBOL))();
            instance_ = inner_->open(error_, sizeof error_);
            if (!instance_) throw std::invalid_argument(error_);
            for (const auto& [k, v] : pending_) passOn(k, v);
        } else if (key == "fault") fault_ = value;
        else if (key == "fault_from") from_ = parseIntegerOption(key, value, 0, 1 << 30);
        else if (key == "fault_samples") count_ = parseIntegerOption(key, value, 0, 1 << 30);
        else if (key == "fault_marker") marker_ = parseIntegerOption(key, value, 0, 1 << 20);
        else if (inner_) passOn(key, value);
        else pending_[key] = value;
    }
    void start(rtmsk_driver_info& info) override {
        if (!inner_) throw std::invalid_argument("option 'inner' is required");
        if (inner_->start(instance_, &info, error_, sizeof error_) != 0) throw std::runtime_error(error_);
        markers_.resize(3 * std::size_t{info.num_markers});
        plates_.resize(9 * std::size_t{info.num_plates});
    }
    int read(rtmsk_driver_sample& s, std::int64_t timeoutNs) override {
        const int rc = inner_->read(instance_, &s, timeoutNs, error_, sizeof error_);
        if (rc == RTMSK_READ_ERROR) throw std::runtime_error(error_);
        if (rc != RTMSK_READ_SAMPLE) return rc;
        const long long k = index_++;
        if (k < from_ || k >= from_ + count_) return rc;
        if (fault_ == "hang")
            for (;;) pause();
        if (s.markers) markers_.assign(s.markers, s.markers + markers_.size());
        if (s.plates) plates_.assign(s.plates, s.plates + plates_.size());
        double* m = markers_.data() + 3 * marker_;
        if (fault_ == "null_markers") s.markers = nullptr;
        else if (fault_ == "null_plates") s.plates = nullptr;
        else if (fault_ == "nan_time") s.device_time_s = std::numeric_limits<double>::quiet_NaN();
        else if (fault_ == "time_back") s.device_time_s -= 1.0;
        else if (fault_ == "time_decreasing") s.device_time_s = 1000.0 - s.device_time_s;  // every stamp earlier than the one before
        else if (fault_ == "inf_marker") m[0] = std::numeric_limits<double>::infinity();
        else if (fault_ == "absurd_marker") m[0] = m[1] = m[2] = 1e300;
        else if (fault_ == "jump_marker") m[0] += 1.0;
        else if (fault_ == "nan_plate") plates_[0] = std::numeric_limits<double>::quiet_NaN();
        if (s.markers) s.markers = markers_.data();
        if (s.plates) s.plates = plates_.data();
        return rc;
    }
    void stop() override {
        if (inner_) inner_->stop(instance_);
    }

private:
    void passOn(const std::string& k, const std::string& v) {
        if (inner_->configure(instance_, k.c_str(), v.c_str(), error_, sizeof error_) != 0) throw std::invalid_argument(error_);
    }
    void* library_ = nullptr;
    const rtmsk_driver* inner_ = nullptr;
    void* instance_ = nullptr;
    char error_[512] = {};
    std::map<std::string, std::string> pending_;
    std::string fault_;
    long long from_ = 20, count_ = 5, marker_ = 0, index_ = 0;
    std::vector<double> markers_, plates_;
};

}  // namespace

RTMSK_EXPORT_DRIVER(Hostile, "hostile", "1.0")
