// An allocation counter for whole processes: LD_PRELOAD=rtmsk_alloc_probe.so
// rtmsk run pipeline.toml. It counts every call of the C allocator (which
// operator new, std::string and Eigen all end in) and exports the count;
// each pipeline process finds it (registry.cpp, runStage) and reports the
// allocations of its steady frames, after warm-up, when it stops. Used by
// tests/test_pipeline.cpp to prove the stages' real-time path allocates nothing.
#include <atomic>
#include <cstddef>

namespace {
std::atomic<unsigned long long> gAllocations{0};
}

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);

__attribute__((visibility("default"))) unsigned long long rtmsk_alloc_probe_count() { return gAllocations.load(std::memory_order_relaxed); }

__attribute__((visibility("default"))) void* malloc(std::size_t n) {
    gAllocations.fetch_add(1, std::memory_order_relaxed);
    return __libc_malloc(n);
}
__attribute__((visibility("default"))) void* calloc(std::size_t n, std::size_t size) {
    gAllocations.fetch_add(1, std::memory_order_relaxed);
    return __libc_calloc(n, size);
}
__attribute__((visibility("default"))) void* realloc(void* p, std::size_t n) {
    gAllocations.fetch_add(1, std::memory_order_relaxed);
    return __libc_realloc(p, n);
}
__attribute__((visibility("default"))) void* aligned_alloc(std::size_t alignment, std::size_t n) {
    gAllocations.fetch_add(1, std::memory_order_relaxed);
    return __libc_memalign(alignment, n);
}
__attribute__((visibility("default"))) void* memalign(std::size_t alignment, std::size_t n) {
    gAllocations.fetch_add(1, std::memory_order_relaxed);
    return __libc_memalign(alignment, n);
}
__attribute__((visibility("default"))) int posix_memalign(void** out, std::size_t alignment, std::size_t n) {
    gAllocations.fetch_add(1, std::memory_order_relaxed);
    *out = __libc_memalign(alignment, n);
    return *out ? 0 : 12;  // ENOMEM
}
}
