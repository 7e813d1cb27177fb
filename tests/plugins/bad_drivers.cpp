// Deliberately broken drivers for the host's refusal tests, one per macro:
// BAD_ABI_MAJOR (built for ABI 2.0), MISSING_READ (no read function),
// TOO_MANY_MARKERS (reports a billion markers but names three).
#include <cstddef>
#include <cstdint>

#include "rtmsk/driver.h"

namespace {
[[maybe_unused]] void* openNothing(char*, std::size_t) { return nullptr; }
[[maybe_unused]] void* openSomething(char*, std::size_t) {
    static int self;
    return &self;
}
[[maybe_unused]] int startTooManyMarkers(void*, rtmsk_driver_info* info, char*, std::size_t) {
    static const char* const names[] = {"a", "b", "c"};
    info->num_markers = 1u << 30;
    info->marker_names = names;
    info->nominal_rate_hz = 100;
    return 0;
}
int configureNothing(void*, const char*, const char*, char*, std::size_t) { return 0; }
[[maybe_unused]] int startNothing(void*, rtmsk_driver_info*, char*, std::size_t) { return 0; }
[[maybe_unused]] int readNothing(void*, rtmsk_driver_sample*, std::int64_t, char*, std::size_t) { return RTMSK_READ_END; }
void stopNothing(void*) {}
void closeNothing(void*) {}
}  // namespace

extern "C" __attribute__((visibility("default"))) const rtmsk_driver* rtmsk_driver_entry(void) {
#if defined(BAD_ABI_MAJOR)
    static const rtmsk_driver d = {sizeof(rtmsk_driver), 2, 0, "future-driver", "9.9", &openNothing, &configureNothing,
                                   &startNothing, &readNothing, &stopNothing, &closeNothing, nullptr};
#elif defined(MISSING_READ)
    static const rtmsk_driver d = {sizeof(rtmsk_driver), RTMSK_DRIVER_ABI_MAJOR, 0, "no-read", "1.0", &openNothing, &configureNothing,
                                   &startNothing, nullptr, &stopNothing, &closeNothing, nullptr};
#elif defined(TOO_MANY_MARKERS)
    static const rtmsk_driver d = {sizeof(rtmsk_driver), RTMSK_DRIVER_ABI_MAJOR, 0, "too-many-markers", "1.0", &openSomething, &configureNothing,
                                   &startTooManyMarkers, &readNothing, &stopNothing, &closeNothing, nullptr};
#endif
    return &d;
}
