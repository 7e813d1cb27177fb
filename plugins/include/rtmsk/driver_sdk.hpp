#pragma once
// Writing a driver in C++: derive from DriverBase, then
//     RTMSK_EXPORT_DRIVER(MyDriver, "my-driver", "1.0")
// exports the ABI's entry symbol with trampolines that turn exceptions into
// error codes and messages, so nothing C++ ever crosses the C boundary.
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>

#include "rtmsk/driver.h"

namespace rtmsk::plugins {

class DriverBase {
public:
    virtual ~DriverBase() = default;
    virtual void configure(const std::string& key, const std::string& value) = 0;  // throw to refuse
    virtual void start(rtmsk_driver_info& info) = 0;
    virtual int read(rtmsk_driver_sample& sample, std::int64_t timeoutNs) = 0;  // RTMSK_READ_*
    virtual void stop() {}
    virtual const char* getStatus() { return nullptr; }  // see rtmsk_driver::get_status
};

// Option values arrive as text. These refuse what std::stod would take
// silently: NaN, infinity, trailing garbage ("1.5x"), values out of range.
inline double parseNumberOption(const std::string& key, const std::string& value, double lo, double hi) {
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    if (value.empty() || !end || *end != '\0' || !(v >= lo && v <= hi))
        throw std::invalid_argument(key + "='" + value + "': expected a number from " + std::to_string(lo) + " to " + std::to_string(hi));
    return v;
}
inline long long parseIntegerOption(const std::string& key, const std::string& value, long long lo, long long hi) {
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(value.c_str(), &end, 10);
    if (value.empty() || !end || *end != '\0' || errno == ERANGE || v < lo || v > hi)
        throw std::invalid_argument(key + "='" + value + "': expected a whole number from " + std::to_string(lo) + " to " + std::to_string(hi));
    return v;
}

inline bool parseFlagOption(const std::string& key, const std::string& value) {
    if (value == "1" || value == "true") return true;
    if (value == "0" || value == "false") return false;
    throw std::invalid_argument(key + "='" + value + "': expected true or false");
}

inline void copyError(const std::exception& e, char* error, std::size_t size) {
    if (size) std::snprintf(error, size, "%s", e.what());
}

template <class Driver>
struct DriverTrampolines {
    static void* open(char* error, std::size_t size) {
        try {
            return new Driver();
        } catch (const std::exception& e) {
            copyError(e, error, size);
            return nullptr;
        }
    }
    static int configure(void* self, const char* key, const char* value, char* error, std::size_t size) {
        try {
            static_cast<Driver*>(self)->configure(key, value);
            return 0;
        } catch (const std::exception& e) {
            copyError(e, error, size);
            return -1;
        }
    }
    static int start(void* self, rtmsk_driver_info* info, char* error, std::size_t size) {
        try {
            static_cast<Driver*>(self)->start(*info);
            return 0;
        } catch (const std::exception& e) {
            copyError(e, error, size);
            return -1;
        }
    }
    static int read(void* self, rtmsk_driver_sample* sample, std::int64_t timeoutNs, char* error, std::size_t size) {
        try {
            return static_cast<Driver*>(self)->read(*sample, timeoutNs);
        } catch (const std::exception& e) {
            copyError(e, error, size);
            return RTMSK_READ_ERROR;
        }
    }
    static void stop(void* self) { static_cast<Driver*>(self)->stop(); }
    static void close(void* self) { delete static_cast<Driver*>(self); }
    static const char* getStatus(void* self) { return static_cast<Driver*>(self)->getStatus(); }
};

}  // namespace rtmsk::plugins

#define RTMSK_EXPORT_DRIVER(DriverClass, NAME, VERSION)                                                               \
    extern "C" __attribute__((visibility("default"))) const rtmsk_driver* rtmsk_driver_entry(void) {                  \
        using T = ::rtmsk::plugins::DriverTrampolines<DriverClass>;                                                   \
        static const rtmsk_driver descriptor = {sizeof(rtmsk_driver), RTMSK_DRIVER_ABI_MAJOR, RTMSK_DRIVER_ABI_MINOR, \
                                                NAME, VERSION, &T::open, &T::configure, &T::start, &T::read, &T::stop, \
                                                &T::close, &T::getStatus};                                                         \
        return &descriptor;                                                                                           \
    }
