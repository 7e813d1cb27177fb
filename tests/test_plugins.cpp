// The driver ABI: the host loads real drivers and refuses broken ones with a
// message naming the plugin; the replay driver delivers the file exactly.
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstring>

#include "rtmsk/frame_gaps.hpp"
#include "cases.hpp"
#include "io/c3d_io.hpp"
#include "io/table_io.hpp"
#include "io/trc_io.hpp"
#include "plugins/host/driver_host.hpp"
#include "test_support.hpp"

using namespace rtmsk;
using namespace rtmsk::test;
using rtmsk::plugins::DriverHost;

namespace {
std::string messageOf(const std::function<void()>& fn) {
    try {
        fn();
    } catch (const std::exception& e) {
        return e.what();
    }
    return "(no error)";
}
const char* kTrc = "opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1.trc";
const char* kGrf = "opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1_grf.xml";
}  // namespace

TEST(DriverHost, FileReplayDeliversTheTrcExactlyWithAlignedPlates) {
    DriverHost host(PLUGIN_DIR "/rtmsk_driver_file_replay.so");
    EXPECT_STREQ(host.getDescriptor().name, "file-replay");
    host.configure("trc", data(kTrc));
    host.configure("external_loads", data(kGrf));
    host.configure("speed", "0");
    const rtmsk_driver_info& info = host.start();
    const MarkerTrajectories trc = readTrc(data(kTrc));
    ASSERT_EQ(info.num_markers, trc.names.size());
    EXPECT_EQ(info.num_plates, 2u);
    EXPECT_EQ(host.getMarkerNames(), trc.names);
    rtmsk_driver_sample s{};
    int frames = 0;
    while (host.read(s, 1'000'000) == RTMSK_READ_SAMPLE) {
        ASSERT_LT(frames, trc.getNumFrames());
        EXPECT_DOUBLE_EQ(s.device_time_s, trc.time[frames]);
        for (std::uint32_t k = 0; k < 3 * info.num_markers; ++k) {
            const double expected = trc.xyz(frames, k);
            if (std::isnan(expected)) EXPECT_TRUE(std::isnan(s.markers[k]));
            else EXPECT_EQ(s.markers[k], expected);
        }
        EXPECT_TRUE(std::isfinite(s.plates[1]));  // right plate Fy
        ++frames;
    }
    EXPECT_EQ(frames, trc.getNumFrames());
}

// walking2.c3d through the C3D driver against OpenSim's verified conversions:
// markers in metres, and plate loads (the ground's reaction on the subject)
// whose force, moment about the plate centre and centre of pressure match
// std_walking2_grfs.sto and std_cop_walking2_grfs.sto. The sign is checked by
// physics as well: in stance the ground pushes the subject up (lab z is up).
TEST(DriverHost, C3dReplayDeliversMarkersAndPlatesAsOpenSimReadsThem) {
    const std::string c3d = data("opensim-core/OpenSim/Tests/shared/walking2.c3d");
    const MarkerTrajectories trc = readTrc(data("opensim-core/OpenSim/Common/Test/std_walking2_markers.trc"));
    const Table origin = readTable(data("opensim-core/OpenSim/Common/Test/std_walking2_grfs.sto"));
    const Table cop = readTable(data("opensim-core/OpenSim/Common/Test/std_cop_walking2_grfs.sto"));
    DriverHost host(PLUGIN_DIR "/rtmsk_driver_c3d_replay.so");
    EXPECT_STREQ(host.getDescriptor().name, "c3d-replay");
    host.configure("file", c3d);
    host.configure("speed", "0");
    const rtmsk_driver_info& info = host.start();
    ASSERT_EQ(host.getMarkerNames(), trc.names);
    ASSERT_EQ(info.num_plates, 2u);
    EXPECT_DOUBLE_EQ(info.nominal_rate_hz, 250.0);
    const C3dTrial trial = readC3d(c3d);
    rtmsk_driver_sample s{};
    int frame = 0, markerRows = 0, plateRows = 0, copRows = 0, plateSampleRows = 0;
    double worstMarker = 0, worstForce = 0, worstMoment = 0, worstCop = 0, worstSampleForce = 0;
    int pushedUp = 0, pulledDown = 0;
    while (host.read(s, 1'000'000) == RTMSK_READ_SAMPLE) {
        const double t = s.device_time_s;
        EXPECT_DOUBLE_EQ(t, frame / 250.0);
        const int r = nearestRow(trc.time, t, 1e-9);
        if (r >= 0) {
            ++markerRows;
            for (std::uint32_t k = 0; k < 3 * info.num_markers; ++k) {
                ASSERT_EQ(std::isnan(s.markers[k]), std::isnan(trc.xyz(r, k))) << "frame " << frame << " column " << k;
                if (!std::isnan(s.markers[k])) worstMarker = std::max(worstMarker, std::abs(s.markers[k] - trc.xyz(r, k)));
            }
        }
        const int g = nearestRow(origin.time, t, 1e-9);
        if (g >= 0) {
            ++plateRows;
            for (int p = 0; p < 2; ++p) {
                const std::string n = std::to_string(p + 1);
                const Eigen::Map<const Eigen::Vector3d> force(s.plates + 9 * p), point(s.plates + 9 * p + 3), torque(s.plates + 9 * p + 6);
                const Eigen::Vector3d center = trial.plates[static_cast<std::size_t>(p)].center * 1e-3;
                const Eigen::Vector3d momentAtCenter = torque + (point - center).cross(force);
                bool loaded = false;
                for (int a = 0; a < 3; ++a) {
                    const std::string ax = "_" + std::to_string(a + 1);
                    const double f = origin.data(g, origin.requireColumn("f" + n + ax, "std"));
                    worstForce = std::max(worstForce, std::abs(force[a] - f));
                    worstMoment = std::max(worstMoment, std::abs(momentAtCenter[a] - 1e-3 * origin.data(g, origin.requireColumn("m" + n + ax, "std"))));
                    if (a == 2) loaded = std::abs(f) > 20.0;
                }
                if (std::abs(force[2]) > 200) ++(force[2] > 0 ? pushedUp : pulledDown);
                if (loaded) {
                    ++copRows;
                    for (int a = 0; a < 3; ++a)
                        worstCop = std::max(worstCop, std::abs(point[a] - 1e-3 * cop.data(g, cop.requireColumn("p" + n + "_" + std::to_string(a + 1), "std"))));
                }
            }
        }
        // ABI 1.4: every analog sample since the previous frame, the last the frame's own (plates[]), against OpenSim's table where it has the sample.
        ASSERT_EQ(s.plate_sample_count, frame == 0 ? 1u : 8u) << "frame " << frame;
        ASSERT_DOUBLE_EQ(s.plate_sample_interval_s, 1 / 2000.0);
        for (int a = 0; a < 18; ++a) ASSERT_EQ(s.plate_samples[9 * 2 * (s.plate_sample_count - 1) + a % 9 + 9 * (a / 9)], s.plates[a]) << frame;
        for (std::uint32_t k = 0; k < s.plate_sample_count; ++k) {
            const int row = nearestRow(origin.time, t - (s.plate_sample_count - 1 - k) * s.plate_sample_interval_s, 1e-9);
            if (row < 0) continue;
            ++plateSampleRows;
            for (int p = 0; p < 2; ++p)
                for (int a = 0; a < 3; ++a)
                    worstSampleForce = std::max(worstSampleForce, std::abs(s.plate_samples[9 * (2 * k + static_cast<std::uint32_t>(p)) + static_cast<std::uint32_t>(a)] -
                                                                           origin.data(row, origin.requireColumn("f" + std::to_string(p + 1) + "_" + std::to_string(a + 1), "std"))));
        }
        ++frame;
    }
    EXPECT_EQ(frame, trial.getNumFrames());
    std::printf("c3d-replay walking2 plate samples: %d matched OpenSim's rows, force worst %.1e N\n", plateSampleRows, worstSampleForce);
    EXPECT_GT(plateSampleRows, plateRows);
    EXPECT_LT(worstSampleForce, 1e-6);
    std::printf("c3d-replay walking2: %d marker rows worst %.2e m (limit 5.2e-5: 5 significant digits), %d plate rows: "
                "force %.1e N, moment %.1e N m, %d loaded centres of pressure %.1e m (limits 1e-6)\n",
                markerRows, worstMarker, plateRows, worstForce, worstMoment, copRows, worstCop);
    EXPECT_EQ(markerRows, trc.getNumFrames());
    EXPECT_GT(plateRows, 40);
    EXPECT_GT(copRows, 10);
    EXPECT_GT(pushedUp, 10) << "in stance the ground pushes the subject up";
    EXPECT_EQ(pulledDown, 0) << "a plate load pulling the subject into the floor has the wrong sign";
    EXPECT_LT(worstMarker, 0.5e-4 + 1e-7 + 1e-7);  // half the reference's last digit (0.05 mm) and 1e-4 mm
    EXPECT_LT(worstForce, 1e-6);
    EXPECT_LT(worstMoment, 1e-6);
    EXPECT_LT(worstCop, 1e-6);
}

// A driver newer than its host writes no appended field past the host's
// struct: c3d-replay (ABI 1.4) read by a 1.3 host, whose sample stops before
// plate_sample_count, leaves the bytes after it untouched.
TEST(DriverHost, ANewerDriverWritesNothingPastAnOlderHostsSample) {
    void* library = dlopen(PLUGIN_DIR "/rtmsk_driver_c3d_replay.so", RTLD_NOW | RTLD_LOCAL);
    ASSERT_NE(library, nullptr) << dlerror();
    const auto entry = reinterpret_cast<rtmsk_driver_entry_fn>(dlsym(library, RTMSK_DRIVER_ENTRY_SYMBOL));
    ASSERT_NE(entry, nullptr);
    const rtmsk_driver* d = entry();
    char error[256] = {};
    void* self = d->open(error, sizeof error);
    ASSERT_NE(self, nullptr) << error;
    const std::string file = data("opensim-core/OpenSim/Tests/shared/walking2.c3d");
    ASSERT_EQ(d->configure(self, "file", file.c_str(), error, sizeof error), 0) << error;
    ASSERT_EQ(d->configure(self, "speed", "0", error, sizeof error), 0) << error;
    rtmsk_driver_info info{};
    info.struct_size = sizeof info;
    ASSERT_EQ(d->start(self, &info, error, sizeof error), 0) << error;
    constexpr std::size_t kHostSize = offsetof(rtmsk_driver_sample, plate_sample_count);  // a 1.3 host's sample
    alignas(rtmsk_driver_sample) unsigned char bytes[sizeof(rtmsk_driver_sample)];
    for (int frame = 0; frame < 3; ++frame) {
        std::memset(bytes, 0xab, sizeof bytes);
        auto* sample = reinterpret_cast<rtmsk_driver_sample*>(bytes);
        std::memset(bytes, 0, kHostSize);
        sample->struct_size = static_cast<std::uint32_t>(kHostSize);
        ASSERT_EQ(d->read(self, sample, 0, error, sizeof error), RTMSK_READ_SAMPLE) << error;
        for (std::size_t b = kHostSize; b < sizeof bytes; ++b) ASSERT_EQ(bytes[b], 0xab) << "byte " << b << " of frame " << frame;
        EXPECT_NE(sample->plates, nullptr);
    }
    d->stop(self);
    d->close(self);
    dlclose(library);
}

TEST(DriverHost, C3dReplayRotatesAxesAndAveragesPlatesOverTheFrame) {
    const std::string c3d = data("opensim-core/OpenSim/Tests/shared/walking2.c3d");
    const C3dTrial trial = readC3d(c3d);
    DriverHost host(PLUGIN_DIR "/rtmsk_driver_c3d_replay.so");
    host.configure("file", c3d);
    host.configure("speed", "0");
    host.configure("axes", "x,z,-y");  // a Z-up lab seen from a Y-up model
    host.configure("plate_alignment", "mean");
    host.start();
    rtmsk_driver_sample s{};
    const int frame = 600;
    for (int i = 0; i <= frame; ++i) ASSERT_EQ(host.read(s, 1'000'000), RTMSK_READ_SAMPLE);
    ASSERT_FALSE(std::isnan(trial.markers(frame, 0))) << "pick a frame where the first marker is seen";
    EXPECT_DOUBLE_EQ(s.markers[0], 1e-3 * trial.markers(frame, 0));
    EXPECT_DOUBLE_EQ(s.markers[1], 1e-3 * trial.markers(frame, 2));
    EXPECT_DOUBLE_EQ(s.markers[2], -1e-3 * trial.markers(frame, 1));
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int k = 0; k < trial.analogPerFrame; ++k)
        mean += calcPlateSample(trial.plates[0], trial.analog.row(frame * trial.analogPerFrame + k)).force / trial.analogPerFrame;
    EXPECT_NEAR(s.plates[0], mean.x(), 1e-9);
    EXPECT_NEAR(s.plates[1], mean.z(), 1e-9);
    EXPECT_NEAR(s.plates[2], -mean.y(), 1e-9);

    DriverHost bad(PLUGIN_DIR "/rtmsk_driver_c3d_replay.so");
    EXPECT_NE(messageOf([&] { bad.configure("axes", "x,y,-z"); }).find("not a rotation"), std::string::npos);
    EXPECT_NE(messageOf([&] { bad.configure("plate_alignment", "cubic"); }).find("nearest or mean"), std::string::npos);
    EXPECT_NE(messageOf([&] { bad.start(); }).find("'file' is required"), std::string::npos);
}

TEST(DriverHost, RealRatePlaybackIsPaced) {
    DriverHost host(PLUGIN_DIR "/rtmsk_driver_synthetic.so");
    host.configure("model", RTMSK_MODELS_DIR "/rtmsk_demo.osim");
    host.configure("rate", "100");
    const rtmsk_driver_info& info = host.start();
    EXPECT_EQ(info.num_markers, 26u);
    rtmsk_driver_sample s{};
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < 11;)
        if (host.read(s, 5'000'000) == RTMSK_READ_SAMPLE) ++i;
    // Frames 0..10 at 100 Hz cannot all arrive before 100 ms have passed.
    EXPECT_GE(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.095);
    EXPECT_EQ(s.frame_number, 10u);
}

TEST(DriverHost, RefusesWrongAbiMissingSymbolMissingFunctionAndBadOptions) {
    const std::string abi = messageOf([] { DriverHost h(PLUGIN_TEST_DIR "/rtmsk_bad_abi_driver.so"); });
    EXPECT_NE(abi.find("rtmsk_bad_abi_driver.so"), std::string::npos) << abi;
    EXPECT_NE(abi.find("built for driver ABI 2.0; this rtmsk speaks ABI " + std::to_string(RTMSK_DRIVER_ABI_MAJOR) + "." + std::to_string(RTMSK_DRIVER_ABI_MINOR)), std::string::npos) << abi;
    const std::string sym = messageOf([] { DriverHost h(PLUGIN_TEST_DIR "/rtmsk_not_a_driver.so"); });
    EXPECT_NE(sym.find("does not export the entry symbol rtmsk_driver_entry"), std::string::npos) << sym;
    const std::string fn = messageOf([] { DriverHost h(PLUGIN_TEST_DIR "/rtmsk_missing_read_driver.so"); });
    EXPECT_NE(fn.find("has no 'read' function"), std::string::npos) << fn;
    const std::string missing = messageOf([] { DriverHost h("/nonexistent/driver.so"); });
    EXPECT_NE(missing.find("/nonexistent/driver.so: cannot be loaded"), std::string::npos) << missing;
    DriverHost host(PLUGIN_DIR "/rtmsk_driver_file_replay.so");
    const std::string opt = messageOf([&] { host.configure("tcr", "x.trc"); });
    EXPECT_NE(opt.find("option 'tcr'"), std::string::npos) << opt;
    EXPECT_NE(opt.find("unknown option"), std::string::npos) << opt;
    const std::string start = messageOf([&] { host.start(); });
    EXPECT_NE(start.find("option 'trc' is required"), std::string::npos) << start;
}

// Device frame numbers (issue 37): a gap of a few frames is that many lost;
// a 32-bit wrap, a counter reset or a leap beyond any real dropout is one
// restart of the counter, never billions of lost frames; QTM's divisor
// steps the numbers.
TEST(FrameGaps, WrapsAndResetsCountOnceAndGapsCountTheirFrames) {
    rtmsk::plugins::FrameGapCounter c;
    for (std::int64_t n : {10, 11, 12, 15, 16}) c.update(n);
    EXPECT_EQ(c.getLost(), 2u);
    EXPECT_EQ(c.getRestarts(), 0u);
    c.update(4294967295LL);  // a leap: the counter was restarted (or forged)
    c.update(0);             // and a 32-bit wrap
    c.update(1);
    c.update(-2147483648LL);  // NatNet's int32 wrapping negative
    EXPECT_EQ(c.getLost(), 2u) << "a restart of the counter is not lost frames";
    EXPECT_EQ(c.getRestarts(), 3u);
    rtmsk::plugins::FrameGapCounter q;
    for (std::int64_t n : {0, 4, 8, 16}) q.update(n, 4);  // divisor 4: one frame missed
    EXPECT_EQ(q.getLost(), 1u);
    q.forgetLast();
    q.update(1000000);  // a new stream: no gap to the last one
    EXPECT_EQ(q.getLost(), 1u);
    EXPECT_EQ(q.getRestarts(), 0u);
}
