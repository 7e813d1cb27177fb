// One-hop latency and throughput, writer -> reader in two processes pinned
// to two cores: rtmsk's SPSC ring (busy-spin) against Boost.Interprocess
// message_queue and a UNIX domain socket, measured in the same run, for frames
// of 64 B to 4 KiB.
//   bench_shm [--samples 100000] [--writer-cpu 0] [--reader-cpu 1]
// Latency: the writer stamps CLOCK_MONOTONIC into the frame and sends one frame
// every 20 us (paced, so no queue builds up); the reader records now - stamp.
#include <sched.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/interprocess/ipc/message_queue.hpp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "bench_support.hpp"
#include "machine_info.hpp"
#include "shm/latency_histogram.hpp"
#include "shm/spsc_ring.hpp"

using namespace rtmsk::shm;
namespace bip = boost::interprocess;

namespace {

int gWriterCpu = 0, gReaderCpu = 1, gSamples = 0;  // from the command line

// The writer's and the reader's processes each on a CPU of its own.
void pin(int cpu) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    sched_setaffinity(0, sizeof(set), &set);
}

template <std::size_t N>
struct alignas(64) Frame {
    std::uint64_t stamp, seq;
    std::uint8_t pad[N - 16];
};

struct Result {
    std::uint64_t p50, p99, p999, max;
    double throughputFps;
};

void spinUntil(std::uint64_t t) {
    while (monotonicNanos() < t) cpuRelax();
}

// Runs reader() in a child pinned to the reader core, writer() here on the writer
// core; the child sends its histogram summary back through a pipe.
template <class Reader, class Writer>
Result runPair(Reader reader, Writer writer) {
    int fds[2];
    if (pipe(fds) != 0) std::exit(1);
    const pid_t child = fork();
    if (child == 0) {
        close(fds[0]);
        pin(gReaderCpu);
        LatencyHistogram h;
        double fps = 0;
        reader(h, fps);
        const Result r{h.getPercentile(0.5), h.getPercentile(0.99), h.getPercentile(0.999), h.getMax(), fps};
        if (write(fds[1], &r, sizeof r) != sizeof r) _exit(1);
        _exit(0);
    }
    close(fds[1]);
    pin(gWriterCpu);
    writer();
    Result r{};
    if (read(fds[0], &r, sizeof r) != sizeof r) std::fprintf(stderr, "reader failed\n");
    close(fds[0]);
    waitpid(child, nullptr, 0);
    return r;
}

constexpr int kThroughputFrames = 1000000;

template <std::size_t N>
Result benchRing() {
    const std::string inst = "bench" + std::to_string(getpid());
    auto ring = SpscRing<Frame<N>>::create(inst, "lat", 1024);
    return runPair(
        [&](LatencyHistogram& h, double& fps) {
            auto r = SpscRing<Frame<N>>::attach(inst, "lat");
            for (int i = 0; i < gSamples; ++i) {
                const Frame<N>* f = r.peek(WaitStrategy::BusySpin);
                h.record(monotonicNanos() - f->stamp);
                r.release();
            }
            const std::uint64_t t0 = monotonicNanos();
            for (int i = 0; i < kThroughputFrames; ++i) {
                if (!r.peek(WaitStrategy::BusySpin)) std::abort();  // busy-spin without a deadline always returns a frame
                r.release();
            }
            fps = kThroughputFrames / ((monotonicNanos() - t0) * 1e-9);
        },
        [&] {
            std::uint64_t next = monotonicNanos() + 1'000'000;
            for (int i = 0; i < gSamples; ++i, next += 20000) {
                spinUntil(next);
                Frame<N>* f = ring.claim(WaitStrategy::BusySpin);
                f->seq = static_cast<std::uint64_t>(i);
                f->stamp = monotonicNanos();
                ring.publish();
            }
            for (int i = 0; i < kThroughputFrames; ++i) {
                Frame<N>* f = ring.claim(WaitStrategy::BusySpin);
                f->seq = static_cast<std::uint64_t>(i);
                ring.publish();
            }
            ring.updSegment().unlink();
        });
}

template <std::size_t N>
Result benchMessageQueue() {
    const std::string name = "rtmsk_bench_mq_" + std::to_string(getpid());
    bip::message_queue::remove(name.c_str());
    bip::message_queue mq(bip::create_only, name.c_str(), 1024, sizeof(Frame<N>));
    const Result r = runPair(
        [&](LatencyHistogram& h, double& fps) {
            bip::message_queue q(bip::open_only, name.c_str());
            Frame<N> f;
            std::size_t got;
            unsigned prio;
            for (int i = 0; i < gSamples; ++i) {
                q.receive(&f, sizeof f, got, prio);
                h.record(monotonicNanos() - f.stamp);
            }
            const std::uint64_t t0 = monotonicNanos();
            for (int i = 0; i < kThroughputFrames; ++i) q.receive(&f, sizeof f, got, prio);
            fps = kThroughputFrames / ((monotonicNanos() - t0) * 1e-9);
        },
        [&] {
            Frame<N> f{};
            std::uint64_t next = monotonicNanos() + 1'000'000;
            for (int i = 0; i < gSamples; ++i, next += 20000) {
                spinUntil(next);
                f.stamp = monotonicNanos();
                mq.send(&f, sizeof f, 0);
            }
            for (int i = 0; i < kThroughputFrames; ++i) mq.send(&f, sizeof f, 0);
        });
    bip::message_queue::remove(name.c_str());
    return r;
}

template <std::size_t N>
Result benchSocket() {
    int sv[2];
    if (socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv) != 0) std::exit(1);
    int buf = 4 << 20;
    setsockopt(sv[0], SOL_SOCKET, SO_SNDBUF, &buf, sizeof buf);
    setsockopt(sv[1], SOL_SOCKET, SO_RCVBUF, &buf, sizeof buf);
    const Result r = runPair(
        [&](LatencyHistogram& h, double& fps) {
            close(sv[0]);
            Frame<N> f;
            for (int i = 0; i < gSamples; ++i) {
                if (read(sv[1], &f, sizeof f) != sizeof f) _exit(1);
                h.record(monotonicNanos() - f.stamp);
            }
            const std::uint64_t t0 = monotonicNanos();
            for (int i = 0; i < kThroughputFrames; ++i)
                if (read(sv[1], &f, sizeof f) != sizeof f) _exit(1);
            fps = kThroughputFrames / ((monotonicNanos() - t0) * 1e-9);
        },
        [&] {
            close(sv[1]);
            Frame<N> f{};
            std::uint64_t next = monotonicNanos() + 1'000'000;
            for (int i = 0; i < gSamples; ++i, next += 20000) {
                spinUntil(next);
                f.stamp = monotonicNanos();
                if (write(sv[0], &f, sizeof f) != sizeof f) std::exit(1);
            }
            for (int i = 0; i < kThroughputFrames; ++i)
                if (write(sv[0], &f, sizeof f) != sizeof f) std::exit(1);
        });
    close(sv[0]);
    return r;
}

void print(const char* transport, std::size_t bytes, const Result& r, const Result& ring) {
    std::printf("%-24s %5zu B  p50 %8.0f ns  p99 %8.0f ns  p99.9 %8.0f ns  max %9.0f ns  %10.0f frames/s  p50 ratio to ring %6.1fx\n",
                transport, bytes, double(r.p50), double(r.p99), double(r.p999), double(r.max), r.throughputFps,
                double(r.p50) / double(ring.p50 ? ring.p50 : 1));
    std::fflush(stdout);
}

template <std::size_t N>
void benchSize() {
    const Result ring = benchRing<N>();
    print("rtmsk SPSC ring (spin)", N, ring, ring);
    print("Boost message_queue", N, benchMessageQueue<N>(), ring);
    print("UNIX domain socket", N, benchSocket<N>(), ring);
    std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
    const rtmsk::bench::CommandLine args(argc, argv, "the shared-memory ring against Boost's message_queue and a UNIX socket: one-way latency and throughput",
                                         {{"--samples", "100000", "latency samples"},
                                          {"--writer-cpu", "0", "the writer's CPU"},
                                          {"--reader-cpu", "1", "the reader's CPU"}});
    gSamples = args.getInt("--samples"), gWriterCpu = args.getInt("--writer-cpu"), gReaderCpu = args.getInt("--reader-cpu");
    args.begin();
    std::printf("writer on CPU %d, reader on CPU %d, %d latency samples at one per 20 us, %d frames for throughput\n\n", gWriterCpu,
                gReaderCpu, gSamples, kThroughputFrames);
    benchSize<64>();
    benchSize<256>();
    benchSize<1024>();
    benchSize<4096>();
    return 0;
}
