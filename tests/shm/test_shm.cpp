// shm/ across real processes (fork + exec of shm_peer): 10 million frames
// through each channel type, checksummed; crashes of writers and readers;
// stale and live segments; layout mismatches; read-only mappings.
#include <gtest/gtest.h>
#include <signal.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <map>
#include <thread>
#include <sstream>
#include <string>
#include <vector>

#include "shm/baton.hpp"
#include "shm/broadcast_ring.hpp"
#include "shm/latency_histogram.hpp"
#include "shm/latest_value.hpp"
#include "shm/spsc_ring.hpp"
#include "shm/work_queue.hpp"
#include "test_frame.hpp"

using namespace rtmsk::shm;
using namespace rtmsk::shm::test;

namespace {

// 10 million by default; RTMSK_SHM_STRESS_FRAMES overrides it for quick local runs.
const std::uint64_t kStressFrames = std::getenv("RTMSK_SHM_STRESS_FRAMES") ? std::strtoull(std::getenv("RTMSK_SHM_STRESS_FRAMES"), nullptr, 10) : 10'000'000;
constexpr std::uint64_t kEnd = ~0ull;

// A unique instance per test, so parallel runs never collide.
std::string instance() {
    return "t" + std::to_string(getpid()) + "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name();
}

struct Peer {
    pid_t pid = -1;
    std::string outFile;
};

Peer startPeer(const std::vector<std::string>& args) {
    Peer p;
    p.outFile = "/tmp/rtmsk_shm_peer_" + std::to_string(getpid()) + "_" + std::to_string(std::rand()) + ".out";
    p.pid = fork();
    if (p.pid == 0) {
        freopen(p.outFile.c_str(), "w", stdout);
        std::vector<char*> argv;
        static std::string exe = SHM_PEER_PATH;
        argv.push_back(exe.data());
        std::vector<std::string> copy = args;
        for (auto& a : copy) argv.push_back(a.data());
        argv.push_back(nullptr);
        execv(exe.c_str(), argv.data());
        _exit(127);
    }
    return p;
}

struct PeerResult {
    int exitCode = -1;
    int signal = 0;
    std::map<std::string, std::uint64_t> values;
};

PeerResult waitPeer(const Peer& p) {
    int status = 0;
    waitpid(p.pid, &status, 0);
    PeerResult r;
    if (WIFEXITED(status)) r.exitCode = WEXITSTATUS(status);
    if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
    std::ifstream in(p.outFile);
    std::string token;
    while (in >> token)
        if (const auto eq = token.find('='); eq != std::string::npos) r.values[token.substr(0, eq)] = std::stoull(token.substr(eq + 1));
    std::remove(p.outFile.c_str());
    return r;
}

// Removes a test's segments whatever happens.
struct Cleanup {
    std::vector<std::string> names;
    ~Cleanup() {
        for (const auto& n : names) shm_unlink(n.c_str());
    }
};

}  // namespace

TEST(ShmStress, SpscTenMillionFramesAcrossProcesses) {
    const std::string inst = instance();
    Cleanup clean{{Segment::nameFor(inst, "spsc")}};
    auto ring = SpscRing<TestFrame>::create(inst, "spsc", 4096);
    const Peer reader = startPeer({"spsc-read", inst, "spsc", std::to_string(kStressFrames)});
    for (std::uint64_t i = 0; i < kStressFrames; ++i) {
        TestFrame* f = ring.claim(WaitStrategy::SpinThenFutex, monotonicNanos() + 20'000'000'000ull);
        ASSERT_NE(f, nullptr) << "reader stalled at " << i;
        fill(*f, i);
        ring.publish();
    }
    const PeerResult r = waitPeer(reader);
    ASSERT_EQ(r.exitCode, 0);
    EXPECT_EQ(r.values.at("read"), kStressFrames);
    EXPECT_EQ(r.values.at("bad"), 0u);  // no loss, duplicate, reordering or torn frame
}

TEST(ShmStress, BroadcastTenMillionFramesTwoReadersCountTheirLaps) {
    const std::string inst = instance();
    Cleanup clean{{Segment::nameFor(inst, "bcast")}};
    auto ring = BroadcastRing<TestFrame>::create(inst, "bcast", 1024);
    std::vector<Peer> readers;
    for (int i = 0; i < 2; ++i) readers.push_back(startPeer({"bcast-read", inst, "bcast", "0"}));
    usleep(200000);  // let them attach; frames before that are simply not theirs
    TestFrame f;
    for (std::uint64_t i = 0; i < kStressFrames; ++i) {
        fill(f, i);
        fill(ring.claim(), i);  // in place, as a real writer does
        ring.publish();
    }
    for (int i = 0; i < 2048; ++i) {  // a whole ring of end frames, so a lapped reader still sees one
        fill(f, kEnd);
        ring.write(f);
    }
    for (const Peer& p : readers) {
        const PeerResult r = waitPeer(p);
        ASSERT_EQ(r.exitCode, 0);
        EXPECT_EQ(r.values.at("bad"), 0u) << "torn, duplicated or reordered frame";
        // Every gap a reader saw is exactly what the ring told it it lost.
        EXPECT_EQ(r.values.at("gaps"), r.values.at("lostBetween"));
        EXPECT_LE(r.values.at("gaps"), r.values.at("lost"));
        // Enough frames for the checks above to mean something; how many a reader
        // keeps up with depends on the machine, since the writer never waits.
        EXPECT_GT(r.values.at("delivered"), 1000u);
        std::printf("broadcast reader: delivered %llu, lost (lapped) %llu, gaps %llu\n", (unsigned long long)r.values.at("delivered"),
                    (unsigned long long)r.values.at("lost"), (unsigned long long)r.values.at("gaps"));
    }
}

TEST(ShmStress, WorkQueueTenMillionFramesEachTakenExactlyOnceByThreeWorkers) {
    const std::string inst = instance();
    Cleanup clean{{Segment::nameFor(inst, "work")}};
    auto q = WorkQueue<TestFrame>::create(inst, "work", 4096);
    std::vector<Peer> workers;
    for (int i = 0; i < 3; ++i) workers.push_back(startPeer({"work-consume", inst, "work", "0"}));
    std::uint64_t sum = 0, sumSq = 0;
    for (std::uint64_t i = 0; i < kStressFrames; ++i) {
        TestFrame* f = q.claim(WaitStrategy::SpinThenFutex, monotonicNanos() + 30'000'000'000ull);
        ASSERT_NE(f, nullptr) << "workers stalled at " << i;
        fill(*f, i);
        q.publish();
        sum += i;
        sumSq += i * i;
    }
    for (int i = 0; i < 3; ++i) {
        TestFrame* f = q.claim(WaitStrategy::SpinThenFutex);
        fill(*f, kEnd);
        q.publish();
    }
    std::uint64_t n = 0, gotSum = 0, gotSq = 0;
    for (const Peer& p : workers) {
        const PeerResult r = waitPeer(p);
        EXPECT_EQ(r.exitCode, 0);
        if (r.exitCode != 0) continue;
        EXPECT_EQ(r.values.at("bad"), 0u);
        n += r.values.at("count");
        gotSum += r.values.at("sum");
        gotSq += r.values.at("sumsq");
        EXPECT_GT(r.values.at("count"), 0u) << "a worker got nothing";
    }
    EXPECT_EQ(n, kStressFrames);
    EXPECT_EQ(gotSum, sum);   // together with the count and the sum of squares:
    EXPECT_EQ(gotSq, sumSq);  // no frame lost and none taken twice
    EXPECT_EQ(q.getReclaimed(), 0u);
}

TEST(ShmStress, LatestValueTenMillionWritesNeverTorn) {
    const std::string inst = instance();
    Cleanup clean{{Segment::nameFor(inst, "latest")}};
    auto slot = LatestValue<TestFrame>::create(inst, "latest");
    TestFrame f;
    fill(f, 0);
    slot.write(f);
    const Peer reader = startPeer({"latest-read", inst, "latest", "0"});
    usleep(100000);
    for (std::uint64_t i = 1; i <= kStressFrames; ++i) {
        fill(slot.beginWrite(), i);  // in place
        slot.endWrite();
    }
    fill(f, kEnd);
    slot.write(f);
    const PeerResult r = waitPeer(reader);
    ASSERT_EQ(r.exitCode, 0);
    EXPECT_EQ(r.values.at("bad"), 0u);
    EXPECT_GT(r.values.at("reads"), 10u);
}

TEST(ShmCrash, WriterKilledMidWriteLeavesNoTornFrameAndGoesStale) {
    const std::string inst = instance();
    Cleanup clean{{Segment::nameFor(inst, "spsc")}};
    const Peer writer = startPeer({"spsc-write-crash", inst, "spsc", "500"});
    // Attach once it exists (it is complete only after the version is published).
    std::unique_ptr<SpscRing<TestFrame>> ring;
    for (int i = 0; i < 2000 && !ring; ++i) {
        try {
            ring = std::make_unique<SpscRing<TestFrame>>(SpscRing<TestFrame>::attach(inst, "spsc"));
        } catch (const std::exception&) {
            usleep(1000);
        }
    }
    ASSERT_TRUE(ring);
    std::uint64_t read = 0;
    while (const TestFrame* f = ring->peek(WaitStrategy::SpinThenFutex, monotonicNanos() + 2'000'000'000ull)) {
        EXPECT_TRUE(isIntact(*f));
        EXPECT_EQ(f->sequence, read);
        ring->release();
        ++read;
    }
    const PeerResult r = waitPeer(writer);
    EXPECT_EQ(r.signal, SIGKILL);
    EXPECT_EQ(read, 500u);  // the half-written frame 500 was never delivered
    EXPECT_TRUE(ring->updSegment().isCreatorGone());
    usleep(300000);
    EXPECT_GT(ring->updSegment().getHeartbeatAgeNs(), 250'000'000u);  // heartbeat stale
    // A restart recreates the segment cleanly over the stale one.
    auto fresh = SpscRing<TestFrame>::create(inst, "spsc", 1024);
    auto reader = SpscRing<TestFrame>::attach(inst, "spsc");
    EXPECT_EQ(reader.getFill(), 0u);
    TestFrame* f = fresh.tryClaim();
    ASSERT_NE(f, nullptr);
    fill(*f, 7);
    fresh.publish();
    const TestFrame* g = reader.tryPeek();
    ASSERT_NE(g, nullptr);
    EXPECT_EQ(g->sequence, 7u);
}

TEST(ShmCrash, ConsumerKilledHoldingAFrameDoesNotWedgeTheOthers) {
    const std::string inst = instance();
    Cleanup clean{{Segment::nameFor(inst, "work")}};
    auto q = WorkQueue<TestFrame>::create(inst, "work", 64);
    // Deterministic on any scheduler: the doomed consumer is alone until it
    // has died holding its 11th frame; only then do the others start.
    const Peer doomed = startPeer({"work-consume", inst, "work", "0", "10"});
    for (std::uint64_t i = 0; i < 11; ++i) {
        TestFrame* f = q.claim(WaitStrategy::SpinThenFutex, monotonicNanos() + 10'000'000'000ull);
        ASSERT_NE(f, nullptr);
        fill(*f, i);
        q.publish();
    }
    EXPECT_EQ(waitPeer(doomed).signal, SIGKILL);
    const Peer a = startPeer({"work-consume", inst, "work", "0"});
    const Peer b = startPeer({"work-consume", inst, "work", "0"});
    const std::uint64_t frames = 20000;
    for (std::uint64_t i = 11; i < frames; ++i) {
        TestFrame* f = q.claim(WaitStrategy::SpinThenFutex, monotonicNanos() + 10'000'000'000ull);
        ASSERT_NE(f, nullptr) << "the queue wedged at frame " << i;
        fill(*f, i);
        q.publish();
    }
    for (int i = 0; i < 2; ++i) {
        TestFrame* f = q.claim(WaitStrategy::SpinThenFutex, monotonicNanos() + 10'000'000'000ull);
        ASSERT_NE(f, nullptr);
        fill(*f, kEnd);
        q.publish();
    }
    const PeerResult ra = waitPeer(a), rb = waitPeer(b);
    ASSERT_EQ(ra.exitCode, 0);
    ASSERT_EQ(rb.exitCode, 0);
    // The doomed worker finished 10 frames, lost 1 (reclaimed and counted), the rest went to a and b.
    EXPECT_EQ(q.getReclaimed(), 1u);
    EXPECT_EQ(ra.values.at("count") + rb.values.at("count") + 10 + q.getReclaimed(), frames);
}

// A read-only reader (a feedback process: it cannot write the ring) asleep
// between frames is woken when one is published: it counts itself in the
// ring's companion word, which the writer reads. Frames 5 ms apart (a
// 200 Hz pipeline): each found within 200 us of its publish, nearly all
// (polling in 2 ms slices, as before the companion, finds about one in ten
// that soon). Without the companion, the reader still reads every frame.
TEST(ShmWait, AReadOnlyBroadcastReaderIsWokenWhenAFrameIsPublished) {
    for (const bool companion : {true, false}) {
        const std::string inst = instance() + (companion ? "c" : "n");
        Cleanup clean{{Segment::nameFor(inst, "bwake")}};
        auto ring = BroadcastRing<TestFrame>::create(inst, "bwake", 64);
        if (!companion) Segment::unlinkName(inst, BroadcastRing<TestFrame>::getAsleepChannel("bwake"));
        const Peer reader = startPeer({"bcast-wake", inst, "bwake", "0"});
        usleep(300000);  // attached, and asleep
        constexpr int kFrames = 100;
        for (int i = 0; i <= kFrames; ++i) {
            TestFrame& f = ring.claim();
            f.sequence = i < kFrames ? static_cast<std::uint64_t>(i) : kEnd;
            f.payload[0] = monotonicNanos();
            ring.publish();
            usleep(5000);
        }
        const PeerResult r = waitPeer(reader);
        ASSERT_EQ(r.exitCode, 0);
        EXPECT_EQ(r.values.at("frames"), static_cast<std::uint64_t>(kFrames));
        EXPECT_EQ(r.values.at("prompt"), companion ? 1u : 0u);
        std::printf("%s: %llu of %d frames found within 200 us of their publish, the latest after %.0f us\n",
                    companion ? "with the companion" : "without it (polling)", (unsigned long long)r.values.at("within200us"), kFrames,
                    r.values.at("worstNs") * 1e-3);
        if (companion) EXPECT_GE(r.values.at("within200us"), static_cast<std::uint64_t>(kFrames * 8 / 10));
    }
}

// One frame at a time, each after the last was taken: the queue wakes the
// lowest-numbered sleeping consumer, so the first to attach takes nearly all
// (the kernel's oldest-sleeper-first would deal them out in turn). The
// other takes one only when its 2 ms sleep slice ends just then.
TEST(ShmWait, AQueueWakesItsFirstSleepingConsumerSoOneTakesTheFramesWhileItKeepsUp) {
    constexpr std::uint64_t kFrames = 200;
    // One trial: two sleeping consumers, then the frames one by one; the first consumer's share.
    const auto runTrial = [&](int trial) -> std::uint64_t {
        const std::string inst = instance() + "t" + std::to_string(trial);
        Cleanup clean{{Segment::nameFor(inst, "work")}};
        auto q = WorkQueue<TestFrame>::create(inst, "work", 64);
        const auto& control = *static_cast<const WorkQueue<TestFrame>::Control*>(q.updSegment().getPayload());
        const auto waitAsleep = [&](std::uint32_t bit) {
            for (int i = 0; i < 5000 && !(control.dataReady.asleepMask.load() & bit); ++i) usleep(1000);
            EXPECT_TRUE(control.dataReady.asleepMask.load() & bit) << "consumer " << bit << " never slept";
        };
        const Peer first = startPeer({"work-consume", inst, "work", "0"});
        waitAsleep(1);
        const Peer second = startPeer({"work-consume", inst, "work", "0"});
        waitAsleep(2);
        for (std::uint64_t i = 0; i < kFrames + 2; ++i) {
            TestFrame* f = q.claim(WaitStrategy::SpinThenFutex, monotonicNanos() + 10'000'000'000ull);
            EXPECT_NE(f, nullptr);
            if (!f) break;
            fill(*f, i < kFrames ? i : kEnd);
            q.publish();
            usleep(2000);
        }
        const PeerResult a = waitPeer(first), b = waitPeer(second);
        EXPECT_EQ(a.exitCode, 0);
        EXPECT_EQ(b.exitCode, 0);
        EXPECT_EQ(a.values.at("count") + b.values.at("count"), kFrames);
        std::printf("trial %d: first consumer %llu frames, second %llu\n", trial, (unsigned long long)a.values.at("count"),
                    (unsigned long long)b.values.at("count"));
        return a.values.at("count");
    };
    // Alone, the first takes 199 of 200; a frame that comes while the first
    // is descheduled (the other tests of `ctest -j` share the cores) goes to
    // the second, as it should: 118 seen once under load. The kernel's own
    // order deals them round the consumers (about 100 each) every time, so
    // the best of three trials tells the two apart however loaded the machine.
    std::uint64_t best = 0;
    for (int trial = 0; trial < 3 && best < kFrames * 7 / 10; ++trial) best = std::max(best, runTrial(trial));
    EXPECT_GE(best, kFrames * 7 / 10) << "in three trials the first consumer never took most of the frames";
}

// The baton across processes: three take turns adding to the count it
// carries, each reading the state block only when another held it since; a
// lost turn, two holders at once or a stale copy would show in the count.
TEST(ShmStress, BatonCarriesItsStateExactlyBetweenThreeProcesses) {
    const std::string inst = instance();
    Cleanup clean{{Segment::nameFor(inst, "baton")}};
    auto baton = Baton::create(inst, "baton", 64);
    constexpr std::uint64_t kTurns = 200000;
    std::vector<Peer> peers;
    for (int i = 0; i < 3; ++i) peers.push_back(startPeer({"baton-count", inst, "baton", std::to_string(kTurns)}));
    std::uint64_t same = 0, moved = 0;
    for (const Peer& p : peers) {
        const PeerResult r = waitPeer(p);
        ASSERT_EQ(r.exitCode, 0);
        EXPECT_EQ(r.values.at("overlaps"), 0u) << "two holders at once";
        same += r.values.at("same"), moved += r.values.at("moved");
    }
    EXPECT_EQ(reinterpret_cast<std::atomic<std::uint64_t>*>(baton.updState())[0].load(), 3 * kTurns);
    EXPECT_EQ(same + moved, 3 * kTurns);
    EXPECT_EQ(baton.getMoves(), moved);
    std::printf("baton: %llu turns, %llu taken over from another process\n", (unsigned long long)(same + moved), (unsigned long long)moved);
}

// A holder that dies keeps the baton until whoever reaps it reclaims it;
// the next holder is told the state was lost.
TEST(ShmCrash, BatonOfADeadHolderIsReclaimedAndItsStateMarkedLost) {
    const std::string inst = instance();
    Cleanup clean{{Segment::nameFor(inst, "baton")}};
    auto baton = Baton::create(inst, "baton", 64);
    const Peer holder = startPeer({"baton-hold-die", inst, "baton", "0"});
    EXPECT_EQ(waitPeer(holder).signal, SIGKILL);
    EXPECT_EQ(baton.getHolder(), holder.pid);
    EXPECT_EQ(baton.tryAcquire(), Baton::Taken::No);
    EXPECT_FALSE(baton.reclaimFrom(getpid())) << "reclaimed from a process that does not hold it";
    EXPECT_TRUE(baton.reclaimFrom(holder.pid));
    EXPECT_EQ(baton.tryAcquire(), Baton::Taken::Lost);
    baton.release();
    EXPECT_EQ(baton.tryAcquire(), Baton::Taken::Same);
    baton.release();
}

TEST(ShmCrash, SpscReaderKilledIsDetectedAndTheWriterDoesNotBlock) {
    const std::string inst = instance();
    Cleanup clean{{Segment::nameFor(inst, "spsc")}};
    auto ring = SpscRing<TestFrame>::create(inst, "spsc", 256);
    const Peer reader = startPeer({"spsc-read", inst, "spsc", "100000", "300"});  // dies after 300 frames
    std::uint64_t written = 0;
    for (;;) {
        TestFrame* f = ring.claim(WaitStrategy::SpinThenFutex, monotonicNanos() + 500'000'000ull);
        if (!f) break;  // bounded wait: the writer is never stuck
        fill(*f, written++);
        ring.publish();
    }
    EXPECT_EQ(waitPeer(reader).signal, SIGKILL);
    EXPECT_EQ(written, 300u + 256u);  // what it read plus a full ring
}

TEST(ShmSegments, LiveSegmentIsNeverClobberedStaleOneIsReplaced) {
    const std::string inst = instance();
    Cleanup clean{{Segment::nameFor(inst, "a"), Segment::nameFor(inst, "b")}};
    auto live = SpscRing<TestFrame>::create(inst, "a", 64);
    try {
        SpscRing<TestFrame>::create(inst, "a", 64);
        ADD_FAILURE() << "a live segment was replaced";
    } catch (const std::exception& e) {
        EXPECT_NE(std::string(e.what()).find("in use by live pid " + std::to_string(getpid())), std::string::npos) << e.what();
    }
    const PeerResult r = waitPeer(startPeer({"create-and-exit", inst, "b", "0"}));
    ASSERT_EQ(r.exitCode, 0);
    auto replaced = SpscRing<TestFrame>::create(inst, "b", 64);  // stale: its creator exited
    EXPECT_EQ(replaced.updSegment().getHeader().creatorPid, getpid());
    struct stat st{};
    ASSERT_EQ(stat(("/dev/shm" + Segment::nameFor(inst, "b")).c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u);  // private by default
}

// A segment whose creator holds its lock but has not written its header yet
// (caught mid-creation, issue 37) is refused without naming "pid 0".
TEST(ShmSegments, ASegmentStillBeingCreatedIsNotNamedAsPidZero) {
    const std::string inst = instance();
    const std::string name = Segment::nameFor(inst, "c");
    Cleanup clean{{name}};
    const int fd = shm_open(name.c_str(), O_RDWR | O_CREAT | O_EXCL, 0600);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(ftruncate(fd, 65536), 0);  // sized, its header still zero
    ASSERT_EQ(flock(fd, LOCK_SH), 0);    // and held, as a creator holds it
    try {
        SpscRing<TestFrame>::create(inst, "c", 64);
        ADD_FAILURE() << "a held segment was replaced";
    } catch (const std::exception& e) {
        EXPECT_EQ(std::string(e.what()).find("pid 0"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("still creating it"), std::string::npos) << e.what();
    }
    close(fd);
}

TEST(ShmSegments, MismatchedLayoutKindOrVersionIsRefused) {
    const std::string inst = instance();
    Cleanup clean{{Segment::nameFor(inst, "x")}};
    auto ring = SpscRing<TestFrame>::create(inst, "x", 64);
    auto messageOf = [](auto fn) {
        try {
            fn();
        } catch (const std::exception& e) {
            return std::string(e.what());
        }
        return std::string("(no error)");
    };
    const std::string frame = messageOf([&] { SpscRing<OtherFrame>::attach(inst, "x"); });
    EXPECT_NE(frame.find("was made for frame 64 B"), std::string::npos) << frame;
    EXPECT_NE(frame.find("expects frame 32 B"), std::string::npos) << frame;
    const std::string kind = messageOf([&] { BroadcastRing<TestFrame>::attachReader(inst, "x"); });
    EXPECT_NE(kind.find("holds a SPSC ring, not a broadcast ring"), std::string::npos) << kind;
    ring.updSegment().updHeader().layoutVersion.store(99);
    const std::string version = messageOf([&] { SpscRing<TestFrame>::attach(inst, "x"); });
    EXPECT_NE(version.find("layout version 99"), std::string::npos) << version;
    const std::string missing = messageOf([&] { SpscRing<TestFrame>::attach(inst, "nothere"); });
    EXPECT_NE(missing.find("does not exist: is the pipeline running?"), std::string::npos) << missing;
}

TEST(ShmSegments, ReadOnlyObserverCannotWrite) {
    const std::string inst = instance();
    Cleanup clean{{Segment::nameFor(inst, "ro")}};
    auto ring = BroadcastRing<TestFrame>::create(inst, "ro", 64);
    const PeerResult r = waitPeer(startPeer({"write-readonly", inst, "ro", "0"}));
    EXPECT_EQ(r.signal, SIGSEGV);
    EXPECT_EQ(r.values.count("wrote"), 0u);
}

TEST(LatencyHistogram, PercentilesWithinItsResolution) {
    LatencyHistogram h;
    for (std::uint64_t v = 1; v <= 100000; ++v) h.record(v);
    for (double p : {0.5, 0.9, 0.99, 0.999}) {
        const double exact = p * 100000;
        EXPECT_GE(static_cast<double>(h.getPercentile(p)), exact) << p;
        EXPECT_LE(static_cast<double>(h.getPercentile(p)), exact * (1 + 1.0 / 128) + 1) << p;
    }
    EXPECT_EQ(h.getMax(), 100000u);
    EXPECT_EQ(h.getMin(), 1u);
    LatencyHistogram other;
    other.record(5'000'000);
    h.merge(other);
    EXPECT_EQ(h.getCount(), 100001u);
    EXPECT_EQ(h.getPercentile(1.0), 5'000'000u);
    for (std::uint64_t v : {0ull, 1ull, 255ull, 256ull, 257ull, 1000ull, 123456789ull, ~0ull}) {
        const int i = LatencyHistogram::indexOf(v);
        EXPECT_GE(LatencyHistogram::upperValueOf(i), v);
        if (i > 0) {
            EXPECT_LT(LatencyHistogram::upperValueOf(i - 1), v);
        }
    }
}

// Regression: with a tiny queue every take goes through the futex path, where a
// waiter used to re-check readiness by taking a frame and then drop it.
TEST(ShmRegression, TinyWorkQueueManyWaitsLosesNothing) {
    const std::string inst = instance();
    Cleanup clean{{Segment::nameFor(inst, "tiny")}};
    auto producer = WorkQueue<TestFrame>::create(inst, "tiny", 8);
    std::atomic<std::uint64_t> count{0}, sum{0};
    std::vector<std::thread> consumers;
    for (int k = 0; k < 3; ++k)
        consumers.emplace_back([&] {
            auto q = WorkQueue<TestFrame>::attach(inst, "tiny");
            for (;;) {
                const auto t = q.take(WaitStrategy::SpinThenFutex, monotonicNanos() + 10'000'000'000ull);
                if (!t.frame) return;
                const bool end = t.frame->sequence == kEnd;
                if (!end) count.fetch_add(1), sum.fetch_add(t.frame->sequence);
                q.finish(t);
                if (end) return;
            }
        });
    const std::uint64_t n = 200000;
    for (std::uint64_t i = 0; i < n; ++i) {
        TestFrame* f = producer.claim(WaitStrategy::SpinThenFutex, monotonicNanos() + 10'000'000'000ull);
        ASSERT_NE(f, nullptr) << "stalled at " << i;
        fill(*f, i);
        producer.publish();
    }
    for (int k = 0; k < 3; ++k) {
        TestFrame* f = producer.claim(WaitStrategy::SpinThenFutex, monotonicNanos() + 10'000'000'000ull);
        ASSERT_NE(f, nullptr);
        fill(*f, kEnd);
        producer.publish();
    }
    for (auto& t : consumers) t.join();
    EXPECT_EQ(count.load(), n);
    EXPECT_EQ(sum.load(), n * (n - 1) / 2);
}
