#include "plugins/host/driver_host.hpp"

#include <dlfcn.h>

#include <cstddef>
#include <cstring>

namespace rtmsk::plugins {

void DriverHost::fail(const std::string& what) const { throw std::runtime_error("driver plugin " + path_ + ": " + what); }

DriverHost::DriverHost(const std::string& path) : path_(path) {
    library_ = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!library_) fail(std::string("cannot be loaded: ") + dlerror());
    auto entry = reinterpret_cast<rtmsk_driver_entry_fn>(dlsym(library_, RTMSK_DRIVER_ENTRY_SYMBOL));
    if (!entry) fail("does not export the entry symbol " RTMSK_DRIVER_ENTRY_SYMBOL "(); is it an rtmsk driver?");
    driver_ = entry();
    if (!driver_) fail(RTMSK_DRIVER_ENTRY_SYMBOL "() returned no descriptor");
    // 1.0 ended with close(); later minors append, read only when present.
    constexpr std::size_t kAbi10Size = offsetof(rtmsk_driver, get_status);
    if (driver_->struct_size < kAbi10Size)
        fail("its descriptor is " + std::to_string(driver_->struct_size) + " bytes, ABI 1.0 needs " + std::to_string(kAbi10Size));
    if (driver_->struct_size >= offsetof(rtmsk_driver, get_status) + sizeof(driver_->get_status)) getStatus_ = driver_->get_status;
    if (driver_->abi_major != RTMSK_DRIVER_ABI_MAJOR)
        fail("was built for driver ABI " + std::to_string(driver_->abi_major) + "." + std::to_string(driver_->abi_minor) +
             "; this rtmsk speaks ABI " + std::to_string(RTMSK_DRIVER_ABI_MAJOR) + "." + std::to_string(RTMSK_DRIVER_ABI_MINOR));
    const struct {
        const void* fn;
        const char* name;
    } required[] = {{reinterpret_cast<const void*>(driver_->open), "open"},
                    {reinterpret_cast<const void*>(driver_->configure), "configure"},
                    {reinterpret_cast<const void*>(driver_->start), "start"},
                    {reinterpret_cast<const void*>(driver_->read), "read"},
                    {reinterpret_cast<const void*>(driver_->stop), "stop"},
                    {reinterpret_cast<const void*>(driver_->close), "close"}};
    for (const auto& r : required)
        if (!r.fn) fail(std::string("its descriptor has no '") + r.name + "' function");
    instance_ = driver_->open(error_, sizeof error_);
    if (!instance_) fail(std::string("open failed: ") + error_);
}

DriverHost::~DriverHost() {
    if (instance_) {
        if (started_) driver_->stop(instance_);
        driver_->close(instance_);
    }
    if (library_) dlclose(library_);
}

void DriverHost::configure(const std::string& key, const std::string& value) {
    if (driver_->configure(instance_, key.c_str(), value.c_str(), error_, sizeof error_) != 0)
        fail("option '" + key + "' = '" + value + "': " + error_);
}

const rtmsk_driver_info& DriverHost::start() {
    info_ = {};
    info_.struct_size = sizeof info_;
    if (driver_->start(instance_, &info_, error_, sizeof error_) != 0) fail(std::string("start failed: ") + error_);
    if (info_.num_markers > 0 && !info_.marker_names) fail("start() reported markers but no marker names");
    if (info_.num_orientations > 0 && !info_.orientation_names) fail("start() reported orientations but no sensor names");
    started_ = true;
    return info_;
}

int DriverHost::read(rtmsk_driver_sample& sample, std::int64_t timeoutNs) {
    sample.struct_size = sizeof sample;
    sample.arrival_ns = 0;  // what a 1.0 driver, which does not know these fields, reports
    sample.lost_frames = 0;
    sample.orientations = nullptr;
    sample.angular_velocities = nullptr;  // 1.3
    sample.accelerations = nullptr;
    sample.plate_sample_count = 0;  // 1.4
    sample.plate_sample_interval_s = 0;
    sample.plate_samples = nullptr;
    const int rc = driver_->read(instance_, &sample, timeoutNs, error_, sizeof error_);
    if (rc == RTMSK_READ_ERROR) fail(std::string("read failed: ") + error_);
    return rc;
}

const char* DriverHost::getStatus() { return getStatus_ ? getStatus_(instance_) : nullptr; }

void DriverHost::stop() {
    if (started_) driver_->stop(instance_);
    started_ = false;
}

std::vector<std::string> DriverHost::getOrientationNames() const {
    std::vector<std::string> names;
    for (std::uint32_t i = 0; i < info_.num_orientations; ++i) names.emplace_back(info_.orientation_names[i] ? info_.orientation_names[i] : "");
    return names;
}

std::vector<std::string> DriverHost::getMarkerNames() const {
    std::vector<std::string> names;
    for (std::uint32_t i = 0; i < info_.num_markers; ++i) names.emplace_back(info_.marker_names[i]);
    return names;
}

}  // namespace rtmsk::plugins
