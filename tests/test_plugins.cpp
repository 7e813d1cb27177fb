// The driver ABI: the host loads real drivers and refuses broken ones with a
// message naming the plugin; the replay driver delivers the file exactly.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

#include "cases.hpp"
#include "core/trc_io.hpp"
#include "driver_host.hpp"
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
    EXPECT_NE(abi.find("built for driver ABI 2.0; this rtmsk speaks ABI 1.0"), std::string::npos) << abi;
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
