// The device-clock alignment (plugins/host/clock_alignment.hpp) against a
// simulated device whose clock has a known offset and drift, behind a link
// with a delay floor, random jitter and bursts: the truth is known, so the
// mapped time must land on "capture time + floor".
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "plugins/host/clock_alignment.hpp"

namespace {

using rtmsk::plugins::ClockAlignment;

struct Link {
    double rateHz = 200;
    double hostStartNs = 5.0e12;    // the host's CLOCK_MONOTONIC when the device's clock reads deviceStartS
    double deviceStartS = 1234.5;   // the device clock is not the host's: an arbitrary offset
    double driftPpm = 75;           // host ns per device second = 1e9 (1 + drift)
    double floorUs = 150;           // least delay: exposure, processing, wire
    double jitterMeanUs = 300;      // exponential above the floor
    double burstProbability = 0.02;  // a late packet: 2 to 20 ms
    double quantumS = 1e-6;         // QTM stamps whole microseconds
};

struct Errors {
    double worstUs = 0, rmsUs = 0, naiveRmsUs = 0;
    int n = 0;
};

// Frames k0..k1 through the link into `clock`; errors of frames at or after kCheck.
Errors run(ClockAlignment& clock, const Link& link, std::mt19937& rng, long k0, long k1, long kCheck, double deviceShiftS = 0) {
    std::exponential_distribution<double> jitter(1.0 / link.jitterMeanUs);
    std::uniform_real_distribution<double> u(0, 1), burst(2000, 20000);
    Errors e;
    double sum = 0, naive = 0;
    for (long k = k0; k < k1; ++k) {
        const double trueS = static_cast<double>(k) / link.rateHz;  // capture, on an ideal timeline
        const double deviceS = std::round((link.deviceStartS + deviceShiftS + trueS) / link.quantumS) * link.quantumS;
        const double captureHostNs = link.hostStartNs + trueS * 1e9 * (1 + link.driftPpm * 1e-6);
        const double delayUs = link.floorUs + jitter(rng) + (u(rng) < link.burstProbability ? burst(rng) : 0);
        const auto arrival = static_cast<std::uint64_t>(captureHostNs + delayUs * 1e3);
        clock.update(deviceS, arrival);
        if (k < kCheck) continue;
        const double errUs = (static_cast<double>(clock.calcHostNs(deviceS)) - (captureHostNs + link.floorUs * 1e3)) * 1e-3;
        e.worstUs = std::max(e.worstUs, std::fabs(errUs));
        sum += errUs * errUs;
        naive += (delayUs - link.floorUs) * (delayUs - link.floorUs);
        ++e.n;
    }
    e.rmsUs = std::sqrt(sum / std::max(e.n, 1));
    e.naiveRmsUs = std::sqrt(naive / std::max(e.n, 1));
    return e;
}

// 60 s at 200 Hz, offset 1234.5 s, +75 ppm, floor 150 µs, jitter mean 300 µs,
// 2 % bursts of 2-20 ms. After the first 8 s window: every frame's scheduled
// arrival within 25 µs of the truth, drift within 2 ppm; the raw arrival is
// off by hundreds of µs (RMS), so the check can fail.
TEST(ClockAlignment, RecoversOffsetAndDriftUnderJitter) {
    for (double drift : {75.0, -40.0, 0.0}) {
        Link link;
        link.driftPpm = drift;
        ClockAlignment clock;
        std::mt19937 rng(static_cast<unsigned>(100 + drift));
        const Errors e = run(clock, link, rng, 0, 60 * 200, 8 * 200);
        std::printf("drift %+.0f ppm: estimated %+.2f ppm, scheduled-arrival error RMS %.2f us, worst %.2f us (raw arrival RMS %.0f us), %d frames\n",
                    drift, clock.getDriftPpm(), e.rmsUs, e.worstUs, e.naiveRmsUs, e.n);
        EXPECT_TRUE(clock.isLocked());
        EXPECT_NEAR(clock.getDriftPpm(), drift, 2.0);
        EXPECT_LT(e.worstUs, 25.0);
        EXPECT_GT(e.naiveRmsUs, 300.0);
        EXPECT_EQ(clock.getResets(), 0u);
    }
}

// 1 kHz over a quiet link (loopback: floor 20 µs, jitter mean 5 µs): within 3 µs.
TEST(ClockAlignment, OneKilohertzQuietLink) {
    Link link;
    link.rateHz = 1000;
    link.floorUs = 20;
    link.jitterMeanUs = 5;
    link.burstProbability = 0.001;
    ClockAlignment clock;
    std::mt19937 rng(11);
    const Errors e = run(clock, link, rng, 0, 30 * 1000, 8 * 1000);
    std::printf("1 kHz: drift %+.2f ppm, error RMS %.3f us, worst %.3f us\n", clock.getDriftPpm(), e.rmsUs, e.worstUs);
    EXPECT_NEAR(clock.getDriftPpm(), 75.0, 1.0);
    EXPECT_LT(e.worstUs, 3.0);
}

// Before the rate is fitted (the first two blocks, 0.5 s) the offset alone
// holds: the error is the drift over that time plus the least jitter seen.
TEST(ClockAlignment, UsableFromTheFirstBlocks) {
    Link link;
    ClockAlignment clock;
    std::mt19937 rng(3);
    const Errors early = run(clock, link, rng, 0, 100, 20);  // 0.1-0.5 s
    EXPECT_FALSE(clock.isLocked());
    std::printf("first 0.5 s: worst %.1f us\n", early.worstUs);
    EXPECT_LT(early.worstUs, 100.0);
}

// The device clock restarts (QTM restarted: time stamps from zero again), and
// jumps forward (a replay skipping): each starts the fit afresh, counted, and
// it converges again within a window.
TEST(ClockAlignment, DeviceClockRestartsAndJumps) {
    Link link;
    ClockAlignment clock;
    std::mt19937 rng(5);
    run(clock, link, rng, 0, 10 * 200, 10 * 200);
    const Errors afterRestart = run(clock, link, rng, 10 * 200, 30 * 200, 19 * 200, -link.deviceStartS - 10.0);  // device reads 0 at 10 s
    EXPECT_EQ(clock.getResets(), 1u);
    EXPECT_LT(afterRestart.worstUs, 25.0);
    const Errors afterJump = run(clock, link, rng, 30 * 200, 50 * 200, 39 * 200, 5.0);
    EXPECT_EQ(clock.getResets(), 2u);
    EXPECT_LT(afterJump.worstUs, 25.0);
    std::printf("after a restart: worst %.1f us; after a 5 s jump: worst %.1f us\n", afterRestart.worstUs, afterJump.worstUs);
}

// A NaN time stamp cannot be placed: it restarts the fit instead of poisoning it.
TEST(ClockAlignment, NanTimeStampDoesNotPoisonTheFit) {
    Link link;
    ClockAlignment clock;
    std::mt19937 rng(9);
    run(clock, link, rng, 0, 2000, 2000);
    clock.update(NAN, 6'000'000'000'000ull);
    const Errors e = run(clock, link, rng, 2000, 6000, 5000);
    EXPECT_TRUE(std::isfinite(clock.getDriftPpm()));
    EXPECT_LT(e.worstUs, 25.0);
}

}  // namespace
