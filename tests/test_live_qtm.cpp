// The Qualisys driver and simulator, checked against what nobody here wrote:
// QTM's own parameter XML (qualisys_cpp_sdk's test data), the official
// JavaScript client qualisys-rt (npm) decoding our simulator, and the source
// C3D. Plus reconnection, UDP and hostile streams.
#include <gtest/gtest.h>
#include <regex>
#include <sys/socket.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <sstream>
#include <thread>

#include "io/c3d_io.hpp"
#include "plugins/host/driver_host.hpp"
#include "plugins/net/socket.hpp"
#include "plugins/qualisys/qtm_protocol.hpp"
#include "plugins/qualisys/qtm_simulator.hpp"
#include "test_support.hpp"

namespace rtmsk {
namespace {

const std::string kDriver = std::string(PLUGIN_DIR) + "/rtmsk_driver_qualisys.so";

// One XML string of a qualisys_cpp_sdk test header, as QTM sends it.
std::string sdkFixture(const std::string& header, const std::string& name) {
    const std::string text = test::readText(test::data("devices/qualisys/cpp_sdk_test_data/" + header));
    const auto at = text.find(name + " =");
    EXPECT_NE(at, std::string::npos) << name;
    // The SDK splits long ones into adjacent raw literals; they end at the declaration's ';'.
    std::string xml;
    for (std::size_t from = at;;) {
        const auto open = text.find("R\"XMLDATA(", from), semicolon = text.find(';', from);
        if (open == std::string::npos || open > semicolon) break;
        const auto close = text.find(")XMLDATA\"", open);
        xml += text.substr(open + 10, close - open - 10);
        from = close + 9;
    }
    return xml;
}

// A scripted QTM's side of the handshake: welcome, Version, GetParameters
// (one label A at 100 Hz, no plates), then it takes the StreamFrames command.
void answerQtmHandshake(const net::Fd& c, qtm::PacketReader& in) {
    std::vector<std::uint8_t> out;
    const auto sendText = [&](qtm::PacketType t, const std::string& text) {
        out.clear();
        qtm::appendString(out, t, text);
        net::sendAll(c.get(), out.data(), out.size(), 1'000'000'000);
    };
    sendText(qtm::PacketType::Command, qtm::kWelcome);
    in.read(c.get(), 2'000'000'000);  // Version
    sendText(qtm::PacketType::Command, "Version set to 1.20");
    in.read(c.get(), 2'000'000'000);  // GetParameters
    sendText(qtm::PacketType::Xml,
             "<QTM_Parameters_Ver_1.20><General><Frequency>100</Frequency></General><The_3D><Label><Name>A</Name></Label></The_3D>"
             "<Force></Force></QTM_Parameters_Ver_1.20>");
    in.read(c.get(), 2'000'000'000);  // StreamFrames
}

C3dTrial walking2() { return readC3d(test::data("opensim-core/OpenSim/Tests/shared/walking2.c3d")); }

struct RunningSimulator {
    qtm::Simulator sim;
    std::atomic<bool> stop{false};
    std::thread thread;
    RunningSimulator(const C3dTrial& t, qtm::SimulatorOptions o) : sim(t, o), thread([this] { sim.run(stop); }) {}
    ~RunningSimulator() {
        stop = true;
        thread.join();
    }
};

qtm::SimulatorOptions anyPort() {
    qtm::SimulatorOptions o;
    o.port = 0;
    return o;
}

int readSample(plugins::DriverHost& d, rtmsk_driver_sample& s, double seconds = 5) {
    const std::uint64_t end = net::monotonicNs() + static_cast<std::uint64_t>(seconds * 1e9);
    while (net::monotonicNs() < end) {
        const int rc = d.read(s, 100'000'000);
        if (rc != RTMSK_READ_TIMEOUT) return rc;
    }
    return RTMSK_READ_TIMEOUT;
}

TEST(QtmParameters, QtmsOwnXmlFromTheCppSdk) {
    qtm::Parameters p;
    qtm::parseParameters(sdkFixture("3d.h", "Get3DSettingsTest"), p, "3d.h");
    EXPECT_TRUE(p.has3d);
    EXPECT_EQ(p.labels.size(), 72u);
    EXPECT_EQ(p.labels.front(), "VF_LeftShoulder");
    EXPECT_EQ(p.axisUpwards, "+Z");
    qtm::parseParameters(sdkFixture("Force.h", "GetForceSettingsTest"), p, "Force.h");
    ASSERT_TRUE(p.hasForce);
    ASSERT_GE(p.plates.size(), 1u);
    const qtm::Plate& plate = p.plates[0];
    EXPECT_EQ(plate.id, 1);
    // Corner 1 of the fixture, mm -> m.
    EXPECT_NEAR(plate.corners[0].x(), 4.669080e-3, 1e-12);
    EXPECT_NEAR(plate.corners[2].y(), 395.980000e-3, 1e-12);
    const Eigen::Matrix3d r = plate.plateToLab;
    EXPECT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
    EXPECT_LT(r(2, 2), -0.99);  // z into the floor of a Z-up lab, as C3D defines a plate
    EXPECT_NEAR(plate.center.x(), (4.669080 + 3.844050 + 593.901992 + 594.332993) / 4e3, 1e-12);
    qtm::parseParameters(sdkFixture("General.h", "GetGeneralSettingsTest"), p, "General.h");
    EXPECT_TRUE(p.hasGeneral);
    EXPECT_GT(p.frequency, 0);
}

// Every parameter document of the SDK's fixtures (issue 36): what QTM sends
// (QTM_Parameters_Ver_*, with components the driver never asks for: 6D,
// analog, calibration, eye trackers, gaze, images, skeletons) is read without
// a complaint; what a client sends QTM (QTM_Settings) is refused, naming it.
TEST(QtmParameters, EveryFixtureOfTheCppSdkIsReadOrRefusedByItsRoot) {
    int read = 0, refused = 0;
    const std::regex declaration("inline const char\\* (\\w+) *=");
    for (const auto& entry : std::filesystem::directory_iterator(test::data("devices/qualisys/cpp_sdk_test_data"))) {
        if (entry.path().extension() != ".h") continue;
        const std::string header = entry.path().filename().string(), text = test::readText(entry.path().string());
        for (std::sregex_iterator i(text.begin(), text.end(), declaration), end; i != end; ++i) {
            const std::string name = (*i)[1], xml = sdkFixture(header, name);
            SCOPED_TRACE(header + " " + name);
            qtm::Parameters p;
            if (xml.find("<QTM_Parameters_Ver_") != std::string::npos) {
                EXPECT_NO_THROW(qtm::parseParameters(xml, p, header));
                ++read;
            } else {
                try {
                    qtm::parseParameters(xml, p, header);
                    ADD_FAILURE() << "accepted as parameters";
                } catch (const std::exception& e) {
                    EXPECT_NE(std::string(e.what()).find("not <QTM_Parameters_Ver_...>"), std::string::npos) << e.what();
                }
                ++refused;
            }
        }
    }
    std::printf("%d parameter documents read, %d settings documents refused\n", read, refused);
    EXPECT_GE(read, 9);
    EXPECT_GE(refused, 10);
}

TEST(QtmParameters, BrokenXmlIsRefusedNamingTheElement) {
    qtm::Parameters p;
    const auto refuses = [&](const std::string& xml, const std::string& words) {
        try {
            qtm::parseParameters(xml, p, "test.xml");
            ADD_FAILURE() << "accepted: " << xml;
        } catch (const std::exception& e) {
            EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
        }
    };
    refuses("<QTM_Parameters_Ver_1.20><General><Frequency>nan</Frequency></General></QTM_Parameters_Ver_1.20>", "General/Frequency");
    refuses("<Foo/>", "root element");
    refuses("<QTM_Parameters_Ver_1.20><The_3D><Labels>3</Labels><Label><Name>A</Name></Label></The_3D></QTM_Parameters_Ver_1.20>", "Labels says 3");
    refuses("<QTM_Parameters_Ver_1.20><Force><Plate><Plate_ID>1</Plate_ID></Plate></Force></QTM_Parameters_Ver_1.20>", "Force/Plate 1 has no Location");
    refuses("<QTM_Parameters_Ver_1.20><General>", "not well-formed");
    // A plate's analog rate times the Force component's samples: NaN, infinite, zero, negative or absurd is refused, naming it.
    for (const char* rate : {"nan", "inf", "0", "-2000", "1e300"})
        refuses(std::string("<QTM_Parameters_Ver_1.20><Force><Plate><Plate_ID>1</Plate_ID><Frequency>") + rate + "</Frequency></Plate></Force></QTM_Parameters_Ver_1.20>",
                "Force/Plate 1/Frequency");
}

TEST(QtmProtocol, FramesRoundTripAndEveryTruncationIsRefused) {
    std::vector<float> xyz = {1.5f, -2.25f, 3.f, NAN, NAN, NAN}, res = {0.1f, 0.2f};
    std::vector<float> forces(2 * 3 * 9);
    for (std::size_t k = 0; k < forces.size(); ++k) forces[k] = static_cast<float>(k) * 0.5f;
    for (bool single : {false, true})
        for (bool residuals : {false, true}) {
            std::vector<std::uint8_t> packet;
            qtm::appendDataPacket(packet, 123456789012ull, 42, xyz.data(), 2, residuals ? res.data() : nullptr, forces.data(), 2, 3, 300, single);
            qtm::Frame f;
            ASSERT_EQ(qtm::decodeData(packet.data() + 8, packet.size() - 8, f), nullptr);
            EXPECT_EQ(f.timestampUs, 123456789012ull);
            EXPECT_EQ(f.frameNumber, 42u);
            ASSERT_EQ(f.markerCount, 2u);
            EXPECT_EQ(f.xyz[1], -2.25f);
            EXPECT_TRUE(std::isnan(f.xyz[3]));
            EXPECT_EQ(f.hasResiduals, residuals);
            ASSERT_EQ(f.plateCount, 2u);
            EXPECT_EQ(f.plates[1].id, 2u);
            EXPECT_EQ(f.plates[1].count, single ? 1u : 3u);
            EXPECT_EQ(f.plates[1].getLast()[0], forces[(1 * 3 + 2) * 9]);  // the latest sample
            for (std::size_t cut = 0; cut + 8 < packet.size(); ++cut)
                EXPECT_NE(qtm::decodeData(packet.data() + 8, cut, f), nullptr) << "truncated to " << cut;
        }
}

TEST(QtmProtocol, HostileCountsAndRandomBytesNeverCrash) {
    std::vector<float> xyz(30, 1.0f);
    std::vector<std::uint8_t> packet;
    qtm::appendDataPacket(packet, 1, 1, xyz.data(), 10, nullptr, nullptr, 0, 0, 0, false);
    qtm::Frame f;
    f.reserve(10, 2);
    auto hostile = packet;
    hostile[8 + 16 + 8] = 0xff, hostile[8 + 16 + 9] = 0xff, hostile[8 + 16 + 11] = 0x7f;  // marker count ~2^31
    EXPECT_NE(qtm::decodeData(hostile.data() + 8, hostile.size() - 8, f), nullptr);
    hostile = packet;
    hostile[8 + 16] = 0xff;  // component size beyond the packet
    EXPECT_NE(qtm::decodeData(hostile.data() + 8, hostile.size() - 8, f), nullptr);
    std::mt19937 rng(7);
    for (int k = 0; k < 20000; ++k) {
        auto bytes = packet;
        for (int j = 0; j < 4; ++j) bytes[8 + rng() % (bytes.size() - 8)] = static_cast<std::uint8_t>(rng());
        qtm::decodeData(bytes.data() + 8, bytes.size() - 8, f);  // any answer; never a crash or a read beyond
    }
}

// walking2.c3d's two plates as the c3d-replay driver delivers them, frame by
// frame: the reference for QTM's (the same ABI convention).
struct ReplayedPlates {
    std::vector<double> plates, samples;  // plates[]; every analog sample of the frame (ABI 1.4)
};
std::vector<ReplayedPlates> replayWalking2Plates() {
    plugins::DriverHost replay(std::string(PLUGIN_DIR) + "/rtmsk_driver_c3d_replay.so");
    replay.configure("file", test::data("opensim-core/OpenSim/Tests/shared/walking2.c3d"));
    replay.configure("speed", "0");
    replay.start();
    std::vector<ReplayedPlates> out;
    rtmsk_driver_sample r{};
    while (replay.read(r, 0) == RTMSK_READ_SAMPLE)
        out.push_back({std::vector<double>(r.plates, r.plates + 18), std::vector<double>(r.plate_samples, r.plate_samples + 18 * r.plate_sample_count)});
    return out;
}

// Frame k of the simulator, read through our driver, equals the C3D frame.
TEST(QtmDriver, SimulatedQtmDeliversTheC3dMarkersAndPlateLoads) {
    const C3dTrial trial = walking2();
    RunningSimulator server(trial, anyPort());
    plugins::DriverHost qtm(kDriver);
    qtm.configure("port", std::to_string(server.sim.getPort()));
    const rtmsk_driver_info& info = qtm.start();
    ASSERT_EQ(info.num_markers, trial.markerNames.size());
    EXPECT_EQ(qtm.getMarkerNames(), trial.markerNames);
    ASSERT_EQ(info.num_plates, 2u);
    EXPECT_DOUBLE_EQ(info.nominal_rate_hz, trial.pointRate);
    // The reference for the plates: the C3D replay driver's loads (same ABI convention).
    const std::vector<ReplayedPlates> replayPlates = replayWalking2Plates();
    const double mm = trial.getPointUnitsToMetres();
    int checked = 0, loaded = 0;
    std::uint64_t lastFrame = 0;
    rtmsk_driver_sample s{};
    for (int n = 0; n < 800; ++n) {
        ASSERT_EQ(readSample(qtm, s), RTMSK_READ_SAMPLE) << qtm.getStatus();
        if (lastFrame) EXPECT_EQ(s.frame_number, lastFrame + 1);
        lastFrame = s.frame_number;
        EXPECT_GT(s.arrival_ns, 0u);
        EXPECT_EQ(s.lost_frames, 0u);
        const int row = static_cast<int>((s.frame_number - 1) % static_cast<std::uint64_t>(trial.getNumFrames()));
        EXPECT_NEAR(s.device_time_s, (s.frame_number - 1) / trial.pointRate, 1e-6);
        for (std::size_t m = 0; m < trial.markerNames.size(); ++m)
            for (int a = 0; a < 3; ++a) {
                const double want = trial.markers(row, static_cast<Eigen::Index>(3 * m) + a) * mm;
                const double got = s.markers[3 * m + static_cast<std::size_t>(a)];
                if (std::isnan(want)) EXPECT_TRUE(std::isnan(got));
                else EXPECT_NEAR(got, want, 2e-7) << trial.markerNames[m];  // float precision of mm
            }
        for (int p = 0; p < 2; ++p) {
            const double* want = &replayPlates[static_cast<std::size_t>(row)].plates[9 * static_cast<std::size_t>(p)];
            const double* got = s.plates + 9 * p;
            for (int a = 0; a < 3; ++a) EXPECT_NEAR(got[a], want[a], 1e-3 + 1e-6 * std::abs(want[a]));
            if (Eigen::Vector3d(want[0], want[1], want[2]).norm() > 100) {  // loaded: the centre of pressure and free torque are defined
                ++loaded;
                for (int a = 3; a < 6; ++a) EXPECT_NEAR(got[a], want[a], 2e-5);
                for (int a = 6; a < 9; ++a) EXPECT_NEAR(got[a], want[a], 2e-3);
            }
        }
        ++checked;
    }
    EXPECT_EQ(checked, 800);
    EXPECT_GT(loaded, 0) << "no frame with a loaded plate was checked";
}

// With QTM's Force component (force = "Force"), every analog sample of the
// frame reaches the ABI (1.4): equal to c3d-replay's samples of the same
// rows, at QTM's plate frequency, the last the frame's plates[].
TEST(QtmDriver, ForceComponentDeliversEveryAnalogSample) {
    const C3dTrial trial = walking2();
    qtm::SimulatorOptions fast = anyPort();
    fast.rate = 1000;  // the whole trial in 1.2 s (the plates' own frequency stays the C3D's)
    RunningSimulator server(trial, fast);
    plugins::DriverHost qtm(kDriver);
    qtm.configure("port", std::to_string(server.sim.getPort()));
    qtm.configure("force", "Force");
    qtm.start();
    const std::vector<ReplayedPlates> replay = replayWalking2Plates();
    rtmsk_driver_sample s{};
    int checked = 0;
    double worstForce = 0, largestForce = 0;
    for (int n = 0; n < trial.getNumFrames(); ++n) {
        ASSERT_EQ(readSample(qtm, s), RTMSK_READ_SAMPLE) << qtm.getStatus();
        const std::size_t row = static_cast<std::size_t>((s.frame_number - 1) % static_cast<std::uint64_t>(trial.getNumFrames()));
        ASSERT_EQ(s.plate_sample_count, static_cast<std::uint32_t>(trial.analogPerFrame));
        EXPECT_DOUBLE_EQ(s.plate_sample_interval_s, 1 / (trial.pointRate * trial.analogPerFrame));
        for (int v = 0; v < 18; ++v) EXPECT_EQ(s.plate_samples[18 * (s.plate_sample_count - 1) + static_cast<std::uint32_t>(v)], s.plates[v]);
        if (row == 0) continue;  // QTM's first frame repeats its one sample; the replay's has it once
        const std::vector<double>& want = replay[row].samples;
        ASSERT_EQ(want.size(), 18u * s.plate_sample_count);
        for (std::size_t k = 0; k < want.size(); ++k)
            if (k % 9 < 3) worstForce = std::max(worstForce, std::abs(s.plate_samples[k] - want[k])), largestForce = std::max(largestForce, std::abs(want[k]));
        ++checked;
    }
    std::printf("QTM Force component: %d frames of %d samples, force worst %.1e N (largest %.0f N) against c3d-replay's samples\n", checked,
                trial.analogPerFrame, worstForce, largestForce);
    EXPECT_GT(checked, 1000);
    EXPECT_GT(largestForce, 100);
    EXPECT_LT(worstForce, 1e-3 + 1e-6 * largestForce);  // QTM sends floats
}

// The official JavaScript client decodes our simulator to the same values as the C3D.
TEST(QtmDriver, OfficialQualisysRtClientDecodesTheSameFrames) {
    const std::string modules = std::getenv("RTMSK_NODE_MODULES") ? std::getenv("RTMSK_NODE_MODULES") : NODE_MODULES_DIR;
    if (!std::filesystem::exists(modules + "/qualisys-rt")) {
        if (std::getenv("CI")) FAIL() << "qualisys-rt is not installed in " << modules << " (.ci/test installs it with npm)";
        GTEST_SKIP() << "qualisys-rt not installed in " << modules << ": npm install --prefix build/vendor qualisys-rt@0.3.1";
    }
    const C3dTrial trial = walking2();
    RunningSimulator server(trial, anyPort());
    const int frames = 300;
    const std::string command = "NODE_PATH=" + modules + " node " + TEST_SOURCE_DIR + "/vendor/qualisys_rt_client.js " +
                                std::to_string(server.sim.getPort()) + " " + std::to_string(frames);
    std::FILE* pipe = popen(command.c_str(), "r");
    ASSERT_NE(pipe, nullptr);
    std::string out;
    char buf[4096];
    while (std::fgets(buf, sizeof buf, pipe)) out += buf;
    ASSERT_EQ(pclose(pipe), 0) << out.substr(0, 2000);
    std::istringstream lines(out);
    std::string line;
    std::getline(lines, line);
    EXPECT_EQ(line, "labels 44 plates 2 frequency 250");
    int seen = 0, markersCompared = 0, platesCompared = 0;
    std::vector<float> xyz, forces;
    const double toMm = trial.getPointUnitsToMetres() * 1e3;
    std::uint64_t k = 0;
    std::size_t marker = 0;
    while (std::getline(lines, line)) {
        std::istringstream w(line);
        std::string tag;
        w >> tag;
        if (tag == "frame") {
            std::uint64_t number = 0;
            double stamp = 0;
            w >> number >> stamp;
            k = number - 1;
            server.sim.calcFrame(k, xyz, forces);
            marker = 0;
            ++seen;
            // qualisys-rt 0.3.1 reads the 64-bit stamp as (low word << 8) + high word: its formula on our bytes.
            const auto us = static_cast<std::uint64_t>(std::llround(static_cast<double>(k) * 1e6 / trial.pointRate));
            EXPECT_EQ(stamp, static_cast<double>(static_cast<std::int32_t>(static_cast<std::uint32_t>(us) << 8)) + static_cast<double>(us >> 32));
        } else if (tag == "m") {
            const int row = static_cast<int>(k % static_cast<std::uint64_t>(trial.getNumFrames()));
            for (int a = 0; a < 3; ++a) {
                std::string v;
                w >> v;
                const double c3d = trial.markers(row, static_cast<Eigen::Index>(3 * marker) + a) * toMm;
                if (v == "null") {  // qualisys-rt's NaN
                    EXPECT_TRUE(std::isnan(xyz[3 * marker + static_cast<std::size_t>(a)]));
                    EXPECT_TRUE(std::isnan(c3d));
                } else {
                    const float js = static_cast<float>(std::strtod(v.c_str(), nullptr));
                    EXPECT_EQ(js, xyz[3 * marker + static_cast<std::size_t>(a)]);
                    EXPECT_EQ(js, static_cast<float>(c3d));  // the C3D value to float precision
                    ++markersCompared;
                }
            }
            ++marker;
        } else if (tag == "p") {
            std::uint32_t id = 0;
            w >> id;
            ASSERT_TRUE(id == 1 || id == 2);
            const float* want = &forces[((id - 1) * server.sim.getSamplesPerFrame() + server.sim.getSamplesPerFrame() - 1) * 9];
            for (int v = 0; v < 9; ++v) {
                double js = 0;
                w >> js;
                EXPECT_EQ(static_cast<float>(js), want[v]) << "plate " << id << " value " << v;
            }
            ++platesCompared;
        }
    }
    EXPECT_EQ(seen, frames);
    EXPECT_GT(markersCompared, 3000);  // walking2 starts with the subject entering the volume: many markers missing
    EXPECT_EQ(platesCompared, 2 * frames);
}

TEST(QtmDriver, UdpStreaming) {
    const C3dTrial trial = walking2();
    RunningSimulator server(trial, anyPort());
    plugins::DriverHost qtm(kDriver);
    qtm.configure("port", std::to_string(server.sim.getPort()));
    net::Fd probe = net::openUdp(net::resolve("127.0.0.1", 0));
    const std::uint16_t udpPort = net::getLocalPort(probe.get());
    probe.reset();
    qtm.configure("udp_port", std::to_string(udpPort));
    qtm.configure("frequency_divisor", "2");
    qtm.start();
    rtmsk_driver_sample s{};
    std::uint64_t last = 0;
    for (int n = 0; n < 50; ++n) {
        ASSERT_EQ(readSample(qtm, s), RTMSK_READ_SAMPLE) << qtm.getStatus();
        if (last) EXPECT_EQ(s.frame_number, last + 2);  // every second frame, none counted lost
        last = s.frame_number;
    }
    EXPECT_EQ(s.lost_frames, 0u);
}

TEST(QtmDriver, WaitsForQtmWhenItGoesAwayAndGoesOnWhenItComesBack) {
    const C3dTrial trial = walking2();
    auto first = std::make_unique<RunningSimulator>(trial, anyPort());
    const std::uint16_t port = first->sim.getPort();
    plugins::DriverHost qtm(kDriver);
    qtm.configure("port", std::to_string(port));
    qtm.start();
    rtmsk_driver_sample s{};
    ASSERT_EQ(readSample(qtm, s), RTMSK_READ_SAMPLE);
    first.reset();  // QTM goes away
    bool waiting = false;
    for (int n = 0; n < 40 && !waiting; ++n) {
        const std::uint64_t t0 = net::monotonicNs();
        const int rc = qtm.read(s, 50'000'000);
        EXPECT_LT(net::monotonicNs() - t0, 1'000'000'000u) << "a read outlasted its timeout: a stop would wait";
        waiting = rc == RTMSK_READ_TIMEOUT && std::string(qtm.getStatus()).find("waiting for QTM at 127.0.0.1:" + std::to_string(port)) == 0;
    }
    EXPECT_TRUE(waiting) << qtm.getStatus();
    qtm::SimulatorOptions again;
    again.port = port;
    RunningSimulator second(trial, again);
    ASSERT_EQ(readSample(qtm, s, 10), RTMSK_READ_SAMPLE) << qtm.getStatus();
    EXPECT_EQ(std::string(qtm.getStatus()).find("streaming from QTM"), 0u) << qtm.getStatus();
}

// A scripted server: QTM's handshake, then frames numbered 1, 2, 5 and a broken one.
TEST(QtmDriver, GapsAreLostFramesAndBrokenFramesAreCountedNotFatal) {
    net::Fd listen = net::listenTcp(net::resolve("127.0.0.1", 0));
    const std::uint16_t port = net::getLocalPort(listen.get());
    std::thread server([&] {
        while (net::waitReadable(listen.get(), 5'000'000'000) <= 0) {}
        net::Fd c(::accept(listen.get(), nullptr, nullptr));
        std::vector<std::uint8_t> out;
        qtm::PacketReader in(1 << 16);
        answerQtmHandshake(c, in);
        const float xyz[3] = {1000, 2000, 3000};
        for (std::uint32_t frame : {1u, 2u, 5u, 6u}) {
            out.clear();
            qtm::appendDataPacket(out, frame * 10000, frame, xyz, 1, nullptr, nullptr, 0, 0, 0, false);
            if (frame == 5) out[8 + 16 + 8] = 9;  // a marker count the component cannot hold
            net::sendAll(c.get(), out.data(), out.size(), 1'000'000'000);
        }
        in.read(c.get(), 2'000'000'000);  // until the driver stops
    });
    plugins::DriverHost qtm(kDriver);
    qtm.configure("port", std::to_string(port));
    qtm.start();
    rtmsk_driver_sample s{};
    std::vector<std::uint64_t> frames;
    for (int n = 0; n < 3; ++n) {
        ASSERT_EQ(readSample(qtm, s), RTMSK_READ_SAMPLE) << qtm.getStatus();
        frames.push_back(s.frame_number);
        EXPECT_NEAR(s.markers[1], 2.0, 1e-12);
    }
    EXPECT_EQ(frames, (std::vector<std::uint64_t>{1, 2, 6}));
    EXPECT_EQ(s.lost_frames, 3u);  // 3 and 4 never sent, 5 refused: the gap from 2 to 6
    EXPECT_NE(std::string(qtm.getStatus()).find("refused"), std::string::npos) << qtm.getStatus();
    qtm.stop();
    server.join();
}

// A scripted server that completes QTM's handshake, takes StreamFrames and
// then sends nothing for 2.5 s (issue 37): the status says so, as the NatNet
// driver does, and says it again when the frames come.
TEST(QtmDriver, AServerThatSendsNothingAfterTheHandshakeIsSaid) {
    net::Fd listen = net::listenTcp(net::resolve("127.0.0.1", 0));
    const std::uint16_t port = net::getLocalPort(listen.get());
    std::atomic<bool> send{false};
    std::thread server([&] {
        while (net::waitReadable(listen.get(), 5'000'000'000) <= 0) {}
        net::Fd c(::accept(listen.get(), nullptr, nullptr));
        std::vector<std::uint8_t> out;
        qtm::PacketReader in(1 << 16);
        answerQtmHandshake(c, in);  // then silence
        while (!send.load()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
        const float xyz[3] = {1000, 2000, 3000};
        out.clear();
        qtm::appendDataPacket(out, 10000, 1, xyz, 1, nullptr, nullptr, 0, 0, 0, false);
        net::sendAll(c.get(), out.data(), out.size(), 1'000'000'000);
        in.read(c.get(), 2'000'000'000);  // until the driver stops
    });
    plugins::DriverHost qtm(kDriver);
    qtm.configure("port", std::to_string(port));
    qtm.start();
    rtmsk_driver_sample s{};
    const std::uint64_t t0 = net::monotonicNs();
    bool said = false;
    while (!said && net::monotonicNs() - t0 < 4'000'000'000ull) {
        EXPECT_EQ(qtm.read(s, 100'000'000), RTMSK_READ_TIMEOUT);
        said = std::string(qtm.getStatus()).find("has sent no frame for") != std::string::npos;
    }
    EXPECT_TRUE(said) << qtm.getStatus();
    EXPECT_GE(net::monotonicNs() - t0, 1'900'000'000ull) << "said before 2 s of silence";
    send = true;
    ASSERT_EQ(readSample(qtm, s), RTMSK_READ_SAMPLE) << qtm.getStatus();
    EXPECT_NE(std::string(qtm.getStatus()).find("again"), std::string::npos) << qtm.getStatus();
    qtm.stop();
    server.join();
}

// The simulator serves what QTM serves (issue 36), checked by a raw client:
// GetState answered with an Event packet; the 3D parameters carry their
// CalibrationTime, each plate its Frequency, type, size, corners (the C3D's
// FORCE_PLATFORM:CORNERS, to the micrometre), origin and channels, in the
// order of the C++ SDK's fixtures; 3D + Force + ForceSingle in one request
// gives three components; and a Force component numbers its first sample.
TEST(QtmSimulator, ServesWhatQtmServes) {
    const C3dTrial trial = walking2();
    RunningSimulator server(trial, anyPort());
    std::string error;
    net::Fd c = net::connectTcp(net::resolve("127.0.0.1", server.sim.getPort()), 2'000'000'000, error);
    ASSERT_TRUE(c.isOpen());
    qtm::PacketReader in(1 << 20);
    std::vector<std::uint8_t> out;
    const auto ask = [&](const std::string& command) {
        out.clear();
        qtm::appendString(out, qtm::PacketType::Command, command);
        ASSERT_TRUE(net::sendAll(c.get(), out.data(), out.size(), 1'000'000'000));
    };
    ASSERT_EQ(in.read(c.get(), 2'000'000'000), qtm::PacketReader::Packet);  // the welcome
    ask("GetState");
    ASSERT_EQ(in.read(c.get(), 2'000'000'000), qtm::PacketReader::Packet);
    EXPECT_EQ(in.getType(), static_cast<std::uint32_t>(qtm::PacketType::Event)) << "GetState: " << in.getText();
    ASSERT_EQ(in.getPayloadSize(), 1u);
    EXPECT_EQ(in.getPayload()[0], 8) << "RT from file started";
    ask("GetParameters All");
    ASSERT_EQ(in.read(c.get(), 2'000'000'000), qtm::PacketReader::Packet);
    const std::string xml(in.getText());
    EXPECT_NE(xml.find("<CalibrationTime>"), std::string::npos);
    EXPECT_NE(xml.find("<Trajectory_Type>Measured</Trajectory_Type>"), std::string::npos);
    EXPECT_NE(xml.find("<Frequency>2000.000000</Frequency>"), std::string::npos) << "each plate's analog rate";
    for (const char* element : {"<Force_Plate_Index>", "<Type>", "<Length>", "<Width>", "<Origin>", "<Channel_No>"})
        EXPECT_NE(xml.find(element), std::string::npos) << element;
    qtm::Parameters p;
    qtm::parseParameters(xml, p, "the simulator");
    ASSERT_EQ(p.plates.size(), trial.plates.size());
    double worst = 0;
    for (std::size_t k = 0; k < p.plates.size(); ++k)
        for (std::size_t n = 0; n < 4; ++n)
            worst = std::max(worst, (p.plates[k].corners[n] - trial.plates[k].corners[n] * trial.getPointUnitsToMetres()).norm());
    EXPECT_LT(worst, 1e-6) << "m: the corners are the C3D's";
    ask("StreamFrames AllFrames 3D Force ForceSingle");
    qtm::Frame f;
    for (int n = 0; n < 20; ++n) {
        ASSERT_EQ(in.read(c.get(), 2'000'000'000), qtm::PacketReader::Packet);
        if (in.getType() == static_cast<std::uint32_t>(qtm::PacketType::Data)) break;
    }
    const std::uint8_t* payload = in.getPayload();
    std::uint32_t components = 0;
    std::memcpy(&components, payload + 12, 4);
    EXPECT_EQ(components, 3u) << "3D, Force and ForceSingle";
    ASSERT_EQ(qtm::decodeData(payload, in.getPayloadSize(), f), nullptr);
    ASSERT_EQ(f.plates.size(), 2u);
    const std::uint32_t perFrame = static_cast<std::uint32_t>(trial.analogPerFrame);
    EXPECT_EQ(f.plates[0].count, perFrame);
    const std::uint64_t k = f.frameNumber - 1;
    EXPECT_EQ(f.plates[0].number, k * perFrame >= perFrame - 1 ? k * perFrame - (perFrame - 1) : 0) << "the first sample's number, not the last's";
    ask("StreamFrames Stop");
}

TEST(QtmDriver, NoServerIsAClearErrorNamingTheAddress) {
    net::Fd holder = net::listenTcp(net::resolve("127.0.0.1", 0));
    const std::uint16_t port = net::getLocalPort(holder.get());
    holder.reset();  // nobody listens there now
    plugins::DriverHost qtm(kDriver);
    qtm.configure("port", std::to_string(port));
    qtm.configure("connect_timeout_s", "0.3");
    try {
        qtm.start();
        FAIL() << "started without a server";
    } catch (const std::exception& e) {
        EXPECT_NE(std::string(e.what()).find("no QTM RT server at 127.0.0.1:" + std::to_string(port)), std::string::npos) << e.what();
    }
    EXPECT_THROW(qtm.configure("force", "Analog"), std::exception);
    EXPECT_THROW(qtm.configure("port", "70000"), std::exception);
}

}  // namespace
}  // namespace rtmsk
