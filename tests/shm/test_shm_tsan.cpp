// The shm channels between threads, built with ThreadSanitizer (see
// tests/CMakeLists.txt). SPSC and work queue are used in place; broadcast and
// latest-value through their word-atomic copy paths (write/tryRead), because
// their in-place seqlock path is by design a race that the sequence check
// resolves, which TSan cannot know. Exit code 0 = clean and correct.
#include <sys/mman.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <thread>
#include <vector>

#include "shm/broadcast_ring.hpp"
#include "shm/latest_value.hpp"
#include "shm/spsc_ring.hpp"
#include "shm/work_queue.hpp"
#include "test_frame.hpp"

using namespace rtmsk::shm;
using namespace rtmsk::shm::test;

namespace {
int failures = 0;
void check(bool ok, const char* what) {
    if (!ok) {
        std::fprintf(stderr, "FAILED: %s\n", what);
        ++failures;
    }
}
constexpr std::uint64_t kFrames = 200000;
const std::string kInstance = "tsan" + std::to_string(getpid());
}  // namespace

int main() {
    const WaitStrategy w = WaitStrategy::SpinThenFutex;
    {
        auto writer = SpscRing<TestFrame>::create(kInstance, "spsc", 256);
        auto reader = SpscRing<TestFrame>::attach(kInstance, "spsc");
        std::uint64_t bad = 0;
        std::thread r([&] {
            for (std::uint64_t i = 0; i < kFrames; ++i) {
                const TestFrame* f = reader.peek(w);
                if (f->sequence != i || !isIntact(*f)) ++bad;
                reader.release();
            }
        });
        for (std::uint64_t i = 0; i < kFrames; ++i) {
            fill(*writer.claim(w), i);
            writer.publish();
        }
        r.join();
        check(bad == 0, "spsc frames intact and in order");
        writer.updSegment().unlink();
    }
    {
        auto producer = WorkQueue<TestFrame>::create(kInstance, "work", 256);
        std::atomic<std::uint64_t> count{0}, sum{0};
        std::vector<std::thread> consumers;
        for (int t = 0; t < 3; ++t)
            consumers.emplace_back([&] {
                auto q = WorkQueue<TestFrame>::attach(kInstance, "work");
                for (;;) {
                    const auto taken = q.take(w);
                    const bool end = taken.frame->sequence == ~0ull;
                    if (!end) {
                        count.fetch_add(1);
                        sum.fetch_add(taken.frame->sequence);
                    }
                    q.finish(taken);
                    if (end) return;
                }
            });
        for (std::uint64_t i = 0; i < kFrames; ++i) {
            fill(*producer.claim(w), i);
            producer.publish();
        }
        for (int t = 0; t < 3; ++t) {
            fill(*producer.claim(w), ~0ull);
            producer.publish();
        }
        for (auto& c : consumers) c.join();
        check(count == kFrames && sum == kFrames * (kFrames - 1) / 2, "work queue: each frame exactly once");
        producer.updSegment().unlink();
    }
    {
        auto writer = BroadcastRing<TestFrame>::create(kInstance, "bcast", 256);
        std::vector<std::thread> readers;
        std::atomic<std::uint64_t> bad{0};
        std::atomic<int> ready{0};
        for (int t = 0; t < 2; ++t)
            readers.emplace_back([&] {
                auto r = BroadcastRing<TestFrame>::attachReader(kInstance, "bcast");
                ready.fetch_add(1);
                TestFrame f;
                std::uint64_t last = 0;
                bool first = true;
                for (;;) {
                    if (!r.read(f, w)) continue;
                    if (!isIntact(f) || (!first && f.sequence != ~0ull && f.sequence <= last)) bad.fetch_add(1);
                    if (f.sequence == ~0ull) return;
                    last = f.sequence;
                    first = false;
                }
            });
        while (ready.load() < 2) std::this_thread::yield();
        TestFrame f;
        for (std::uint64_t i = 0; i < kFrames; ++i) {
            fill(f, i);
            writer.write(f);
        }
        for (int i = 0; i < 512; ++i) {
            fill(f, ~0ull);
            writer.write(f);
        }
        for (auto& r : readers) r.join();
        check(bad == 0, "broadcast frames intact and increasing");
        writer.updSegment().unlink();
    }
    {
        auto writer = LatestValue<TestFrame>::create(kInstance, "latest");
        std::atomic<bool> done{false};
        std::uint64_t bad = 0;
        std::thread r([&] {
            auto slot = LatestValue<TestFrame>::attach(kInstance, "latest");
            TestFrame f;
            while (!done.load()) {
                if (slot.read(f) > 0 && !isIntact(f)) ++bad;
            }
        });
        TestFrame f;
        for (std::uint64_t i = 0; i < kFrames; ++i) {
            fill(f, i);
            writer.write(f);
        }
        done.store(true);
        r.join();
        check(bad == 0, "latest value never torn");
        writer.updSegment().unlink();
    }
    std::printf("%d passed, %d failed\n", 4 - failures, failures);
    return failures ? 1 : 0;
}
