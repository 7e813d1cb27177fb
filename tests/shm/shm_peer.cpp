// The other process of the shm tests, started with fork+exec:
//   shm_peer <role> <instance> <channel> <count> [extra]
// It prints one result line "key=value ..." on stdout and exits 0, or exits
// non-zero with the reason on stderr. Crash roles kill themselves mid-operation.
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "shm/baton.hpp"
#include "shm/broadcast_ring.hpp"
#include "shm/latest_value.hpp"
#include "shm/spsc_ring.hpp"
#include "shm/work_queue.hpp"
#include "test_frame.hpp"

using namespace rtmsk::shm;
using namespace rtmsk::shm::test;

namespace {
int fail(const std::string& why) {
    std::fprintf(stderr, "shm_peer: %s\n", why.c_str());
    return 2;
}
constexpr std::uint64_t kEnd = ~0ull;  // sequence of the end-of-stream frames
}  // namespace

int main(int argc, char** argv) {
    if (argc < 5) return fail("usage: shm_peer <role> <instance> <channel> <count> [extra]");
    const std::string role = argv[1], inst = argv[2], chan = argv[3];
    const std::uint64_t count = std::strtoull(argv[4], nullptr, 10);
    const std::uint64_t extra = argc > 5 ? std::strtoull(argv[5], nullptr, 10) : 0;
    const WaitStrategy wait = WaitStrategy::SpinThenFutex;
    try {
        if (role == "spsc-read") {
            // Reads `count` frames, checking order and checksums; dies after `extra` frames if extra > 0.
            auto ring = SpscRing<TestFrame>::attach(inst, chan);
            std::uint64_t bad = 0;
            for (std::uint64_t i = 0; i < count; ++i) {
                if (extra && i == extra) raise(SIGKILL);
                const TestFrame* f = ring.peek(wait, monotonicNanos() + 20'000'000'000ull);
                if (!f) return fail("timed out at frame " + std::to_string(i));
                if (f->sequence != i || !isIntact(*f)) ++bad;
                ring.release();
                if ((i & 1023) == 0) ring.readerBeat();
            }
            std::printf("read=%llu bad=%llu\n", (unsigned long long)count, (unsigned long long)bad);
            return 0;
        }
        if (role == "spsc-write-crash") {
            // Creates the ring, publishes `count` frames, then dies halfway through writing the next.
            auto ring = SpscRing<TestFrame>::create(inst, chan, 1024);
            for (std::uint64_t i = 0; i < count; ++i) {
                TestFrame* f = ring.claim(wait);
                fill(*f, i);
                ring.publish();
            }
            TestFrame* f = ring.claim(wait);
            f->sequence = count;
            f->payload[0] = 12345;  // half a frame: no checksum, never published
            std::fflush(stdout);
            raise(SIGKILL);
        }
        if (role == "bcast-read") {
            auto ring = BroadcastRing<TestFrame>::attachReader(inst, chan);
            std::uint64_t delivered = 0, bad = 0, gaps = 0, last = 0, lostAtFirst = 0, lostAtLast = 0;
            bool first = true;
            TestFrame f;
            for (;;) {
                if (!ring.read(f, wait, monotonicNanos() + 20'000'000'000ull)) return fail("timed out");
                if (!isIntact(f)) {
                    ++bad;
                    continue;
                }
                if (f.sequence == kEnd) break;
                if (!first) {
                    if (f.sequence <= last) ++bad;  // duplicate or out of order
                    else gaps += f.sequence - last - 1;
                }
                if (first) lostAtFirst = ring.getLost();
                first = false;
                last = f.sequence;
                lostAtLast = ring.getLost();
                ++delivered;
            }
            // Between its first and last delivered frames, every frame it did not get
            // must be one the ring counted as lost: lostBetween == gaps.
            std::printf("delivered=%llu bad=%llu gaps=%llu lost=%llu lostBetween=%llu\n", (unsigned long long)delivered,
                        (unsigned long long)bad, (unsigned long long)gaps, (unsigned long long)ring.getLost(),
                        (unsigned long long)(lostAtLast - lostAtFirst));
            return 0;
        }
        if (role == "bcast-wake") {
            // A read-only reader that sleeps between frames: how late it wakes
            // for each (payload[0]: the writer's publish time), until an end frame.
            auto ring = BroadcastRing<TestFrame>::attachReader(inst, chan);
            std::uint64_t frames = 0, within200us = 0, worst = 0;
            TestFrame f;
            for (;;) {
                if (!ring.read(f, wait, monotonicNanos() + 20'000'000'000ull)) return fail("timed out");
                const std::uint64_t late = monotonicNanos() - f.payload[0];
                if (f.sequence == kEnd) break;
                ++frames;
                within200us += late < 200'000 ? 1 : 0;
                worst = late > worst ? late : worst;
            }
            std::printf("frames=%llu within200us=%llu worstNs=%llu prompt=%d\n", (unsigned long long)frames, (unsigned long long)within200us,
                        (unsigned long long)worst, ring.isWokenPromptly() ? 1 : 0);
            return 0;
        }
        if (role == "work-consume") {
            // Takes frames until an end frame; dies holding one if extra > 0 (after `extra` frames).
            auto q = WorkQueue<TestFrame>::attach(inst, chan);
            std::uint64_t n = 0, sum = 0, sumSq = 0, bad = 0;
            for (;;) {
                const auto t = q.take(wait, monotonicNanos() + 30'000'000'000ull);
                if (!t.frame) return fail("timed out");
                if (extra && n == extra) raise(SIGKILL);  // holding the slot
                const TestFrame& f = *t.frame;
                const bool end = f.sequence == kEnd;
                if (!end) {
                    if (!isIntact(f)) ++bad;
                    ++n;
                    sum += f.sequence;
                    sumSq += f.sequence * f.sequence;
                }
                q.finish(t);
                if (end) break;
            }
            std::printf("count=%llu sum=%llu sumsq=%llu bad=%llu\n", (unsigned long long)n, (unsigned long long)sum,
                        (unsigned long long)sumSq, (unsigned long long)bad);
            return 0;
        }
        if (role == "baton-count") {
            // Adds 1 to the count the baton carries, `count` times, each time
            // holding it: its own copy while it held it last (Taken::Same),
            // else the one in the state block. Checks no one else is inside.
            auto baton = Baton::attach(inst, chan, 64);
            auto* block = reinterpret_cast<std::atomic<std::uint64_t>*>(baton.updState());  // [0] the count, [1] someone inside
            std::uint64_t mine = 0, same = 0, moved = 0, overlaps = 0;
            for (std::uint64_t done = 0; done < count;) {
                const Baton::Taken t = baton.tryAcquire();
                if (t == Baton::Taken::No) continue;
                if (block[1].exchange(1, std::memory_order_relaxed)) ++overlaps;
                if (t == Baton::Taken::Same)
                    ++same;
                else
                    mine = block[0].load(std::memory_order_relaxed), ++moved;
                ++mine, ++done;
                block[0].store(mine, std::memory_order_relaxed);
                block[1].store(0, std::memory_order_relaxed);
                baton.release();
            }
            std::printf("same=%llu moved=%llu overlaps=%llu\n", (unsigned long long)same, (unsigned long long)moved,
                        (unsigned long long)overlaps);
            return 0;
        }
        if (role == "baton-hold-die") {
            auto baton = Baton::attach(inst, chan, 64);
            if (baton.tryAcquire() == Baton::Taken::No) return fail("the baton was held");
            raise(SIGKILL);
        }
        if (role == "latest-read") {
            auto slot = LatestValue<TestFrame>::attach(inst, chan);
            TestFrame f;
            std::uint64_t reads = 0, bad = 0, version = 0, lastSeq = 0;
            while (true) {
                const std::uint64_t v = slot.readNewer(f, version, wait, monotonicNanos() + 20'000'000'000ull);
                if (v <= version) return fail("timed out");
                if (!isIntact(f) || (reads && f.sequence != kEnd && f.sequence < lastSeq)) ++bad;
                version = v;
                ++reads;
                if (f.sequence == kEnd) break;
                lastSeq = f.sequence;
            }
            std::printf("reads=%llu bad=%llu\n", (unsigned long long)reads, (unsigned long long)bad);
            return 0;
        }
        if (role == "create-and-exit") {
            // Creates a segment and exits without removing it: a stale segment.
            auto ring = SpscRing<TestFrame>::create(inst, chan, 64);
            std::printf("pid=%d\n", getpid());
            std::fflush(stdout);
            _exit(0);
        }
        if (role == "write-readonly") {
            // Maps a broadcast ring read-only and tries to write into it: must fault.
            auto ring = BroadcastRing<TestFrame>::attachReader(inst, chan, Access::ReadOnly);
            volatile std::uint64_t* p = static_cast<volatile std::uint64_t*>(const_cast<void*>(ring.updSegment().getPayload()));
            *p = 42;
            std::printf("wrote\n");
            return 0;
        }
        return fail("unknown role " + role);
    } catch (const std::exception& e) {
        return fail(e.what());
    }
}
