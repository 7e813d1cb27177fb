// Deliberately broken drivers for the host's refusal tests, one per macro:
// BAD_ABI_MAJOR (built for ABI 2.0), MISSING_READ (no read function).
#include <cstddef>
#include <cstdint>

#include "rtmsk_driver.h"

namespace {
void* openNothing(char*, std::size_t) { return nullptr; }
int configureNothing(void*, const char*, const char*, char*, std::size_t) { return 0; }
int startNothing(void*, rtmsk_driver_info*, char*, std::size_t) { return 0; }
[[maybe_unused]] int readNothing(void*, rtmsk_driver_sample*, std::int64_t, char*, std::size_t) { return RTMSK_READ_END; }
void stopNothing(void*) {}
void closeNothing(void*) {}
}  // namespace

extern "C" __attribute__((visibility("default"))) const rtmsk_driver* rtmsk_driver_entry(void) {
#if defined(BAD_ABI_MAJOR)
    static const rtmsk_driver d = {sizeof(rtmsk_driver), 2, 0, "future-driver", "9.9", &openNothing, &configureNothing,
                                   &startNothing, &readNothing, &stopNothing, &closeNothing};
#elif defined(MISSING_READ)
    static const rtmsk_driver d = {sizeof(rtmsk_driver), RTMSK_DRIVER_ABI_MAJOR, 0, "no-read", "1.0", &openNothing, &configureNothing,
                                   &startNothing, nullptr, &stopNothing, &closeNothing};
#endif
    return &d;
}
