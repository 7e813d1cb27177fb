#pragma once
// Loads a driver plugin and holds one instance of it. Every refusal names
// the plugin file and the reason: not loadable, no entry symbol, wrong ABI
// major version, a struct too small, a missing function.
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "rtmsk/driver.h"

namespace rtmsk::plugins {

class DriverHost {
public:
    // Loads the library; throws std::runtime_error naming `path` on any ABI problem.
    explicit DriverHost(const std::string& path);
    ~DriverHost();
    DriverHost(const DriverHost&) = delete;
    DriverHost& operator=(const DriverHost&) = delete;

    const rtmsk_driver& getDescriptor() const { return *driver_; }
    const std::string& getPath() const { return path_; }

    void configure(const std::string& key, const std::string& value);
    const rtmsk_driver_info& start();
    // [rt] RTMSK_READ_* ; on error throws with the driver's message.
    int read(rtmsk_driver_sample& sample, std::int64_t timeoutNs);
    void stop();
    // [rt] The driver's status line (ABI 1.1), or nullptr.
    const char* getStatus();
    std::vector<std::string> getMarkerNames() const;
    std::vector<std::string> getOrientationNames() const;  // ABI 1.2; empty for older drivers

private:
    std::string path_;
    void* library_ = nullptr;
    const rtmsk_driver* driver_ = nullptr;
    void* instance_ = nullptr;
    rtmsk_driver_info info_{};
    bool started_ = false;
    const char* (*getStatus_)(void*) = nullptr;
    char error_[512] = {};
    [[noreturn]] void fail(const std::string& what) const;
};

}  // namespace rtmsk::plugins
