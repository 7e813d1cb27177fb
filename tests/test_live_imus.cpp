// Wireless IMUs over UDP. The x-IMU3 codec against byte sequences written
// out from x-io's protocol description (ximu3_protocol.hpp); the NGIMU's OSC
// codec against oscpack (Debian's liboscpack, code nobody here wrote) both
// ways; and both drivers against eight simulated devices that stream the
// OpenSense tutorial's walk with clocks of their own (offsets of minutes,
// drifts of ±105 ppm), one sampling 4 ms late, one dropping every 7th sample
// (x-IMU3: ASCII and binary messages mixed), alone and through the pipeline.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <atomic>
#include <cmath>
#include <thread>

#include "io/table_io.hpp"
#include "plugins/host/driver_host.hpp"
#include "plugins/net/socket.hpp"
#include <osc/OscOutboundPacketStream.h>
#include <osc/OscReceivedElements.h>

#include "plugins/imu_udp/imu_simulator.hpp"
#include "plugins/ngimu/ngimu_protocol.hpp"
#include "plugins/ximu3/ximu3_protocol.hpp"
#include "pipeline_support.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "tools/imu_tool.hpp"

namespace rtmsk {
namespace {

using ximu3::Decoder;
using ximu3::Message;

struct Decoded {
    std::vector<Message> messages;
    std::vector<std::string> errors;
};
Decoded decodeAll(const std::vector<std::uint8_t>& bytes, std::size_t chunk = 0) {
    Decoded d;
    Decoder decoder;
    const std::size_t step = chunk ? chunk : bytes.size();
    for (std::size_t at = 0; at < bytes.size(); at += step)
        decoder.process(
            bytes.data() + at, std::min(step, bytes.size() - at), [&](const Message& m) { d.messages.push_back(m); },
            [&](const char* why) { d.errors.emplace_back(why); });
    return d;
}
std::vector<std::uint8_t> bytesOf(const std::string& text) { return {text.begin(), text.end()}; }

// A binary quaternion message whose stamp holds both bytes that must be
// escaped, written out byte by byte: id 'Q' + 0x80, the stamp
// 0x0000'0000'000A'DB0A little-endian with 0x0A -> DB DC and 0xDB -> DB DD,
// w = 1.0f (00 00 80 3F), x = y = z = 0, the terminator.
TEST(XImu3Protocol, BinaryQuaternionIsByteStuffedAsTheProtocolSpecifies) {
    const std::vector<std::uint8_t> expected = {0xD1, 0xDB, 0xDC, 0xDB, 0xDD, 0xDB, 0xDC, 0, 0, 0, 0, 0, 0x00, 0x00, 0x80, 0x3F,
                                                0,    0,    0,    0,    0,    0,    0,    0, 0, 0, 0, 0, 0x0A};
    std::vector<std::uint8_t> out;
    ximu3::appendQuaternion(out, {0x000ADB0A, 1.f, 0.f, 0.f, 0.f}, true);
    EXPECT_EQ(out, expected);
    const Decoded d = decodeAll(expected);
    ASSERT_TRUE(d.errors.empty()) << d.errors.front();
    ASSERT_EQ(d.messages.size(), 1u);
    EXPECT_EQ(d.messages[0].kind, Message::Kind::Quaternion);
    EXPECT_EQ(d.messages[0].quaternion.timestampUs, 0x000ADB0Au);
    EXPECT_EQ(d.messages[0].quaternion.w, 1.f);
}

// ASCII as the devices print it ("\r\n"; the vendor's older quaternion
// format ends in "\n" alone), and every float and stamp exactly through a
// binary round trip, split at every byte boundary.
TEST(XImu3Protocol, AsciiAndBinaryMessagesDecodeExactlyAcrossDatagramBoundaries) {
    const Decoded ascii = decodeAll(bytesOf("Q,1234567,0.5,0.5,-0.5,0.5\r\nI,1234570,1.25,-2.5,3,0.01,-0.02,0.98\r\nQ,42,1,0,0,0\n"));
    ASSERT_TRUE(ascii.errors.empty()) << ascii.errors.front();
    ASSERT_EQ(ascii.messages.size(), 3u);
    EXPECT_EQ(ascii.messages[0].quaternion.timestampUs, 1234567u);
    EXPECT_EQ(ascii.messages[0].quaternion.z, 0.5f);
    EXPECT_EQ(ascii.messages[1].kind, Message::Kind::Inertial);
    EXPECT_EQ(ascii.messages[1].inertial.gyroscopeDegPerS[1], -2.5f);
    EXPECT_EQ(ascii.messages[1].inertial.accelerometerG[2], 0.98f);
    EXPECT_EQ(ascii.messages[2].quaternion.timestampUs, 42u);

    std::vector<std::uint8_t> stream;
    std::vector<ximu3::QuaternionMessage> sent;
    std::uint32_t bits = 0x0A0ADBDB;  // floats and stamps full of bytes to escape
    for (int k = 0; k < 200; ++k) {
        bits = bits * 1664525u + 1013904223u;
        float f[4];
        for (int a = 0; a < 4; ++a) {
            std::uint32_t b = (bits ^ static_cast<std::uint32_t>(a * 0x0ADB0A0B)) & 0x7F7FFFFF;  // finite
            std::memcpy(&f[a], &b, 4);
        }
        sent.push_back({static_cast<std::uint64_t>(bits) << 24 | 0xDB0A, f[0], f[1], f[2], f[3]});
        ximu3::appendQuaternion(stream, sent.back(), k % 3 != 0);
        ximu3::appendInertial(stream, {sent.back().timestampUs, {f[1], f[2], f[3]}, {f[0], f[2], f[1]}}, k % 2 == 0);
    }
    for (std::size_t chunk : {std::size_t{1}, std::size_t{7}, std::size_t{1400}}) {
        const Decoded d = decodeAll(stream, chunk);
        ASSERT_TRUE(d.errors.empty()) << d.errors.front();
        ASSERT_EQ(d.messages.size(), 400u);
        for (std::size_t k = 0; k < sent.size(); ++k) {
            const ximu3::QuaternionMessage& q = d.messages[2 * k].quaternion;
            EXPECT_EQ(q.timestampUs, sent[k].timestampUs);
            // ASCII's "%.9g" round-trips every float.
            EXPECT_EQ(q.w, sent[k].w);
            EXPECT_EQ(q.x, sent[k].x);
            EXPECT_EQ(q.y, sent[k].y);
            EXPECT_EQ(q.z, sent[k].z);
            EXPECT_EQ(d.messages[2 * k + 1].inertial.accelerometerG[1], sent[k].y);
        }
    }
}

// Broken input is refused and counted, never decoded into values; the
// stream recovers at the next terminator.
TEST(XImu3Protocol, BrokenMessagesAreRefusedAndTheStreamRecovers) {
    std::vector<std::uint8_t> good;
    ximu3::appendQuaternion(good, {7, 1.f, 0.f, 0.f, 0.f}, true);
    auto withGood = [&](std::vector<std::uint8_t> bad) {
        bad.insert(bad.end(), good.begin(), good.end());
        return decodeAll(bad);
    };
    struct Case {
        std::vector<std::uint8_t> bytes;
        const char* error;
    } cases[] = {
        {{0xD1, 0xDB, 0x00, 0x0A}, "invalid escape"},
        {{0xD1, 0x01, 0x02, 0x0A}, "wrong length"},
        {bytesOf("Q,12,1,0,0\r\n"), "cannot be parsed"},
        {bytesOf("Q,-12,1,0,0,0\r\n"), "cannot be parsed"},
        {bytesOf("Q,12,1,0,0,0,9\r\n"), "cannot be parsed"},
        {bytesOf("I,12,1x,0,0,0,0,0\r\n"), "cannot be parsed"},
        {[] {
             std::vector<std::uint8_t> b(5000, 0x41);  // no terminator for 4096 bytes: its tail, to the next, goes with it
             b.push_back(0x0A);
             return b;
         }(),
         "overran"},
    };
    for (const Case& c : cases) {
        const Decoded d = withGood(c.bytes);
        ASSERT_EQ(d.errors.size(), 1u) << c.error;
        EXPECT_NE(d.errors[0].find(c.error), std::string::npos) << d.errors[0];
        ASSERT_EQ(d.messages.size(), 1u) << c.error;
        EXPECT_EQ(d.messages[0].quaternion.timestampUs, 7u);
    }
    // Commands, responses and other data messages are not errors: skipped.
    const Decoded other = withGood(bytesOf("{\"ping\":null}\nB,12,99,4.1,1\r\nM,3,0.1,0.2,0.3\r\n"));
    EXPECT_TRUE(other.errors.empty());
    ASSERT_EQ(other.messages.size(), 4u);
    EXPECT_EQ(other.messages[0].kind, Message::Kind::Other);
    EXPECT_EQ(other.messages[3].kind, Message::Kind::Quaternion);
}

// ---- the driver against simulated devices ----


const std::string kWalk = "opensim-models/Tutorials/Inverese_Kinematics_with_IMUs/walking_orientations.sto";

QuaternionTable someRows(const QuaternionTable& all, Eigen::Index first, Eigen::Index rows) {
    QuaternionTable t;
    t.table = all.table;
    t.table.time = all.table.time.segment(first, rows);
    t.table.data.resize(0, 0);
    const auto n = static_cast<Eigen::Index>(all.table.labels.size());
    t.orientations.assign(all.orientations.begin() + first * n, all.orientations.begin() + (first + rows) * n);
    return t;
}

std::vector<std::uint16_t> freePorts(std::size_t n) {
    std::vector<net::Fd> held;
    std::vector<std::uint16_t> ports;
    for (std::size_t k = 0; k < n; ++k) {
        held.push_back(net::openUdp(net::resolve("127.0.0.1", 0)));
        ports.push_back(net::getLocalPort(held.back().get()));
    }
    return ports;
}

using Protocol = plugins::ImuSimulatorOptions::Protocol;
std::string pluginOf(Protocol p) { return std::string(PLUGIN_DIR) + (p == Protocol::Ngimu ? "/rtmsk_driver_ngimu.so" : "/rtmsk_driver_ximu3.so"); }
std::string nameOf(const ::testing::TestParamInfo<Protocol>& p) { return p.param == Protocol::Ngimu ? "NGIMU" : "XImu3"; }

class WirelessImus : public ::testing::TestWithParam<Protocol> {};

TEST_P(WirelessImus, EightDevicesWithTheirOwnClocksDeliverTheWalkTimeAligned) {
    const QuaternionTable walk = someRows(readQuaternionTable(test::data(kWalk)), 0, 400);
    const std::size_t n = walk.table.labels.size();
    ASSERT_EQ(n, 8u);
    plugins::ImuSimulatorOptions o;
    o.protocol = GetParam();
    o.ports = freePorts(n);
    o.asciiSensors = {2, 5};
    o.dropEvery = 7;
    o.dropSensor = 3;
    o.phaseS = {0, 0, 0, 0, 0, 0, 0.004};  // sensor 6 samples 4 ms after the others: slerped to their instant
    o.loop = false;
    plugins::ImuSimulator devices(walk, o);

    plugins::DriverHost driver(pluginOf(GetParam()));
    driver.configure("sensors", devices.getSensorsOption());
    driver.configure("address", "127.0.0.1");
    // Long enough for a dropped sample's successor (a period later) and for
    // a loaded machine's late sends; the default, 5 ms, favours latency.
    driver.configure("max_wait_ms", "25");
    const rtmsk_driver_info& info = driver.start();
    ASSERT_EQ(info.num_orientations, n);
    EXPECT_STREQ(info.orientation_names[3], walk.table.labels[3].c_str());

    std::atomic<bool> stop{false};
    std::thread serve([&] { devices.run(stop); });
    const double rate = devices.getRate();
    // Sensor 0 (the reference) stamps file time t as 1000 + t (1 - 105e-6) s.
    auto rowOf = [&](double deviceS) { return static_cast<Eigen::Index>(std::llround((deviceS - 1000) / (1 - 105e-6) * rate)); };
    int frames = 0, exact = 0, interpolated = 0, missing = 0, missingDropped = 0, slerpedDropped = 0, inertialChecked = 0;
    double worst = 0, worstInterpolated = 0, worstDropped = 0, worstGyro = 0, worstAccel = 0;
    std::uint64_t lastFrame = 0;
    const std::uint64_t deadline = net::monotonicNs() + 20'000'000'000ULL;
    rtmsk_driver_sample s{};
    while (net::monotonicNs() < deadline) {
        const int rc = driver.read(s, 200'000'000);
        if (rc == RTMSK_READ_TIMEOUT && devices.getSamplesServed() == static_cast<std::uint64_t>(walk.table.time.size())) break;
        if (rc != RTMSK_READ_SAMPLE) continue;
        ++frames;
        if (lastFrame) {
            EXPECT_EQ(s.frame_number, lastFrame + 1) << "the reference sensor drops nothing";
        }
        lastFrame = s.frame_number;
        const Eigen::Index row = rowOf(s.device_time_s);
        ASSERT_GE(row, 0);
        ASSERT_LT(row, walk.table.time.size());
        for (std::size_t k = 0; k < n; ++k) {
            const double* q = s.orientations + 4 * k;
            const bool dropped = k == 3 && devices.isDropped(3, static_cast<std::uint64_t>(row));
            if (std::isnan(q[0])) {
                (dropped ? missingDropped : missing) += 1;
                continue;
            }
            const double angle = Eigen::AngleAxisd(Eigen::Quaterniond(q[0], q[1], q[2], q[3]).conjugate() * walk.at(row, k)).angle();
            if (dropped) {
                worstDropped = std::max(worstDropped, angle);  // between its neighbours, slerped
                ++slerpedDropped;
                continue;
            }
            if (k == 6) {
                worstInterpolated = std::max(worstInterpolated, angle);
                ++interpolated;
                continue;
            }
            worst = std::max(worst, angle);
            ++exact;
            if (std::isnan(s.angular_velocities[3 * k]) || row + 1 >= walk.table.time.size()) continue;
            const Eigen::AngleAxisd turn(walk.at(row, k).conjugate() * walk.at(row + 1, k));
            const Eigen::Vector3d omega = turn.axis() * turn.angle() * rate;
            const Eigen::Vector3d up = walk.at(row, k).conjugate() * Eigen::Vector3d(0, 0, 9.80665);
            for (int a = 0; a < 3; ++a) {
                worstGyro = std::max(worstGyro, std::abs(s.angular_velocities[3 * k + static_cast<std::size_t>(a)] - omega[a]));
                worstAccel = std::max(worstAccel, std::abs(s.accelerations[3 * k + static_cast<std::size_t>(a)] - up[a]));
            }
            ++inertialChecked;
        }
    }
    stop = true;
    serve.join();
    const std::string status = driver.getStatus() ? driver.getStatus() : "";
    std::printf("%s: %d frames; sensor-frames at the same instant %d (worst %.2e rad), interpolated %d (worst %.2e rad), missing %d; "
                "dropped samples: missing %d, slerped %d within %.2e rad; inertial (%d): gyro %.2e rad/s, accel %.2e m/s^2\n%s\n",
                nameOf({GetParam(), 0}).c_str(), frames, exact, worst, interpolated, worstInterpolated, missing, missingDropped, slerpedDropped, worstDropped, inertialChecked, worstGyro, worstAccel, status.c_str());
    EXPECT_GE(frames, 390);
    // Every sensor's stamps aligned to the reference's instant: the sample
    // sent for the same row, to float precision (a loaded machine's delays
    // could push one past a quarter period: then slerped, within the walk's
    // motion over a period).
    EXPECT_GE(exact, (frames - 2) * 6);
    EXPECT_LT(worst, 0.05);
    // The 4-ms-late sensor, slerped between its samples to the frame's
    // instant: the file's row, but for the alignment's error times the
    // segment's speed and slerp's second-order difference.
    EXPECT_GE(interpolated, frames - 2);
    EXPECT_LT(worstInterpolated, 5e-3);
    // A dropped sample: slerped between its neighbours, two periods apart
    // (within the walk's motion); missing only without a neighbour (the last).
    EXPECT_LT(worstDropped, 0.05);
    EXPECT_GE(slerpedDropped, 400 / 7 - 2);
    EXPECT_LE(missingDropped, 2);
    EXPECT_LE(missing, 16);  // the first frames, before every device has sent
    EXPECT_GT(inertialChecked, frames * 6);
    EXPECT_LT(worstGyro, 1e-3);   // float's 7 digits of deg/s
    EXPECT_LT(worstAccel, 1e-5);  // and of g
    // Every 7th of 400 samples was not sent: 58, of which the first (before
    // any) and the last (nothing after it) leave no gap to see.
    EXPECT_NE(status.find("dropouts: " + walk.table.labels[3] + " 56"), std::string::npos) << status;
    EXPECT_NE(status.find("all streaming"), std::string::npos) << status;
}

// Silence and a broken sensor are said, not hidden: the status names the
// sensors not heard from, and refused messages count as lost.
TEST(XImu3Driver, StatusNamesSilentSensorsAndBrokenMessagesCount) {
    const auto ports = freePorts(2);
    plugins::DriverHost driver(std::string(PLUGIN_DIR) + "/rtmsk_driver_ximu3.so");
    EXPECT_THROW(driver.configure("sensors", "a=1,a=2"), std::runtime_error);
    EXPECT_THROW(driver.configure("sensors", "a=1,b=1"), std::runtime_error);
    EXPECT_THROW(driver.configure("sensors", "a:1"), std::runtime_error);
    EXPECT_THROW(driver.configure("rate", "fast"), std::runtime_error);
    driver.configure("sensors", "pelvis_imu=" + std::to_string(ports[0]) + ",torso_imu=" + std::to_string(ports[1]));
    driver.configure("address", "127.0.0.1");
    driver.start();
    rtmsk_driver_sample s{};
    EXPECT_EQ(driver.read(s, 20'000'000), RTMSK_READ_TIMEOUT);
    const std::string waiting = driver.getStatus();
    EXPECT_NE(waiting.find("waiting for pelvis_imu (port " + std::to_string(ports[0]) + ") torso_imu"), std::string::npos) << waiting;

    const net::Fd device = net::openUdp(net::resolve("127.0.0.1", 0));
    const net::Endpoint to = net::resolve("127.0.0.1", ports[0]);
    std::vector<std::uint8_t> out = {0xD1, 0xDB, 0x00, 0x0A};  // a bad escape
    ximu3::appendQuaternion(out, {1000, 1.f, 0.f, 0.f, 0.f}, true);
    ::sendto(device.get(), out.data(), out.size(), 0, reinterpret_cast<const sockaddr*>(&to.address), sizeof to.address);
    // torso_imu never speaks: the frame goes out after max_wait_ms without it.
    int rc = RTMSK_READ_TIMEOUT;
    for (int k = 0; k < 50 && rc != RTMSK_READ_SAMPLE; ++k) rc = driver.read(s, 50'000'000);
    ASSERT_EQ(rc, RTMSK_READ_SAMPLE);
    EXPECT_EQ(s.orientations[0], 1.0);
    EXPECT_TRUE(std::isnan(s.orientations[4]));
    EXPECT_EQ(s.lost_frames, 1u);
}

// Spoofed datagrams (issue 37): the device's host is the configured
// `source` (or, without it, the first sender); a datagram from any other
// host (here 127.0.0.2, another loopback address) is dropped, counted and
// named in the status, and never reaches a frame.
TEST(XImu3Driver, DatagramsFromAnotherHostAreDroppedAndCounted) {
    for (const bool configured : {false, true}) {
        const auto ports = freePorts(1);
        plugins::DriverHost driver(std::string(PLUGIN_DIR) + "/rtmsk_driver_ximu3.so");
        driver.configure("sensors", "pelvis_imu=" + std::to_string(ports[0]));
        driver.configure("address", "127.0.0.1");
        if (configured) driver.configure("source", "127.0.0.1");
        driver.start();
        const net::Fd device = net::openUdp(net::resolve("127.0.0.1", 0)), spoofer = net::openUdp(net::resolve("127.0.0.2", 0));
        const net::Endpoint to = net::resolve("127.0.0.1", ports[0]);
        const auto send = [&](const net::Fd& from, float w, std::uint64_t us) {
            std::vector<std::uint8_t> out;
            ximu3::appendQuaternion(out, {us, w, 0.f, 0.f, std::sqrt(1 - w * w)}, true);
            ::sendto(from.get(), out.data(), out.size(), 0, reinterpret_cast<const sockaddr*>(&to.address), sizeof to.address);
        };
        rtmsk_driver_sample s{};
        if (configured) send(spoofer, 0.5f, 500);  // first, before the device: still not taken
        send(device, 1.f, 1000);
        int rc = RTMSK_READ_TIMEOUT;
        for (int k = 0; k < 50 && rc != RTMSK_READ_SAMPLE; ++k) rc = driver.read(s, 50'000'000);
        ASSERT_EQ(rc, RTMSK_READ_SAMPLE);
        EXPECT_EQ(s.orientations[0], 1.0);
        for (int k = 0; k < 5; ++k) send(spoofer, 0.5f, 2000 + 1000 * static_cast<std::uint64_t>(k));
        send(device, 1.f, 2000);
        rc = RTMSK_READ_TIMEOUT;
        for (int k = 0; k < 50 && rc != RTMSK_READ_SAMPLE; ++k) rc = driver.read(s, 50'000'000);
        ASSERT_EQ(rc, RTMSK_READ_SAMPLE);
        EXPECT_EQ(s.orientations[0], 1.0) << "a spoofed orientation reached a frame";
        const std::string status = driver.getStatus();
        EXPECT_NE(status.find("from other hosts than the devices' (first 127.0.0.2)"), std::string::npos) << status;
        EXPECT_NE(status.find("; ignoring "), std::string::npos) << status;  // the count, redrawn at each power of ten
    }
}

// The whole chain: eight simulated x-IMU3s (their own clocks, one dropping
// two of every 9 samples) -> the driver -> the pipeline's IMU IK (calibrated
// Rajagopal, as PipelineImu's orientation replay) -> ik.mot. Each recorded
// pose is the offline IMU IK's of the same row of the file (the device sends
// float32: within 1e-4 rad), and the dropped samples are exactly the
// orientations the summary counts as missing, beyond the first frames'.
TEST_P(WirelessImus, LiveImuIkFromDevicesEqualsOfflineImuIk) {
    const std::string dir = test::tempDir("ximu3");
    const std::string instance = "xi" + std::to_string(getpid());
    const std::string model = test::data("opensim46/imu/Rajagopal2015_opensense_calibrated.osim");
    const QuaternionTable part = someRows(readQuaternionTable(test::data(kWalk)), 1050, 300);  // 10.5 s to 13.49 s
    plugins::ImuSimulatorOptions o;
    o.protocol = GetParam();
    o.ports = freePorts(part.table.labels.size());
    // Two in a row: the gap (three periods) is wider than the driver slerps
    // across (2.5), so each dropped sample is missing however late the
    // driver reads its sockets; one alone would be slerped whenever the
    // sample after it was already there.
    o.dropEvery = 9;
    o.dropRun = 2;
    o.dropSensor = 4;
    plugins::ImuSimulator devices(part, o);
    const int frames = 250;
    const std::string config = dir + "/pipeline.toml";
    std::ofstream(config) << "instance = \"" << instance << "\"\n[model]\nfile = \"" << model << "\"\n[ik]\nworkers = 1\naccuracy = 1e-5\n"
                          << "[imu]\nsensor_to_opensim = [-1.5707963267948966, 0, 0]\n[driver]\nplugin = \"" PLUGIN_DIR
                          << (GetParam() == Protocol::Ngimu ? "/rtmsk_driver_ngimu.so" : "/rtmsk_driver_ximu3.so") << "\"\n[driver.options]\nsensors = \"" << devices.getSensorsOption()
                          << "\"\naddress = \"127.0.0.1\"\nmax_frames = \"" << frames << "\"\n[output]\ndirectory = \"" << dir << "/out\"\n";
    std::atomic<bool> stop{false};
    std::thread serve;
    const test::RunResult run = test::runPipeline(config, [&] { serve = std::thread([&] { devices.run(stop); }); });
    stop = true;
    serve.join();
    ASSERT_EQ(run.exitCode, 0) << run.output;

    const Table ik = readTable(dir + "/out/ik.mot");
    ASSERT_EQ(ik.time.size(), frames) << run.output;
    const Model m = loadOsimModel(model);
    ImuIkSetup setup;
    setup.orientationsFile = test::data(kWalk);
    setup.sensorToOpenSim = {-M_PI / 2, 0, 0};
    setup.timeRange = std::pair{part.table.time[0] - 1e-9, part.table.time[299] + 1e-9};
    const ImuIkResult offline = runImuIk(m, setup);
    ASSERT_EQ(offline.time.size(), 300);
    ASSERT_NEAR(offline.time[0], part.table.time[0], 1e-9);
    double worst = 0;
    std::uint64_t dropped = 0;
    for (Eigen::Index r = 0; r < ik.time.size(); ++r) {
        // The reference (sensor 0) stamps the file's time t as 1000 + t (1 - 105e-6) s; laps follow on.
        const auto sample = static_cast<std::uint64_t>(std::llround((ik.time[r] - 1000) / (1 - 105e-6) * devices.getRate()));
        if (devices.isDropped(4, sample)) {
            ++dropped;
            continue;  // tracked without that sensor: another optimum
        }
        worst = std::max(worst, (test::qFromRow(m, ik, static_cast<int>(r)) - offline.q.row(static_cast<Eigen::Index>(sample % 300)).transpose()).cwiseAbs().maxCoeff());
    }
    const auto at = run.output.find("IMU orientations missing (sensor-frames; IK tracked the other sensors) ");
    ASSERT_NE(at, std::string::npos) << run.output;
    const std::uint64_t missing = std::stoull(run.output.substr(at + 71));
    std::printf("%s -> pipeline: %d frames, worst |q| difference from offline IMU IK %.2e; dropped samples %llu, missing orientations %llu\n",
                nameOf({GetParam(), 0}).c_str(), frames, worst, static_cast<unsigned long long>(dropped), static_cast<unsigned long long>(missing));
    EXPECT_LT(worst, 1e-4);
    EXPECT_GE(missing, dropped);
    EXPECT_LE(missing, dropped + 16);  // and the first frames', before every device had sent
}

INSTANTIATE_TEST_SUITE_P(Protocols, WirelessImus, ::testing::Values(Protocol::XImu3, Protocol::Ngimu), nameOf);

// ---- NGIMU's OSC against oscpack ----

ngimu::Message decodeOne(const std::uint8_t* data, std::size_t size, std::vector<ngimu::Message>& all, const char*& why) {
    all.clear();
    why = ngimu::decodePacket(data, size, [&](const ngimu::Message& m) { all.push_back(m); });
    return all.empty() ? ngimu::Message{} : all.back();
}

// What oscpack writes, we read: a bundle stamped 3.25 s with /sensors and
// /quaternion, beside messages of other types in a nested bundle.
TEST(NgimuOsc, ReadsWhatOscpackWrites) {
    char buffer[1024];
    osc::OutboundPacketStream p(buffer, sizeof buffer);
    const osc::uint64 tag = (osc::uint64{3} << 32) | 0x40000000u;  // 3.25 s
    p << osc::BeginBundle(tag);
    p << osc::BeginMessage("/battery") << 97.5f << std::int32_t{3600} << "charged" << osc::EndMessage;
    p << osc::BeginMessage("/sensors") << 1.5f << -2.25f << 30.0f << 0.01f << -0.02f << 0.98f << 20.0f << -5.0f << 40.0f << 1013.25f << osc::EndMessage;
    p << osc::BeginBundle(tag + 1) << osc::BeginMessage("/quaternion") << 0.5f << 0.5f << -0.5f << 0.5f << osc::EndMessage << osc::EndBundle;
    p << osc::EndBundle;
    std::vector<ngimu::Message> all;
    const char* why = nullptr;
    decodeOne(reinterpret_cast<const std::uint8_t*>(p.Data()), p.Size(), all, why);
    ASSERT_EQ(why, nullptr) << why;
    ASSERT_EQ(all.size(), 3u);
    EXPECT_EQ(all[0].kind, ngimu::Message::Kind::Other);
    ASSERT_EQ(all[1].kind, ngimu::Message::Kind::Sensors);
    EXPECT_EQ(all[1].sensors.timeTag, tag);
    EXPECT_EQ(ngimu::calcTimeTagSeconds(all[1].sensors.timeTag), 3.25);
    EXPECT_EQ(all[1].sensors.gyroscopeDegPerS[1], -2.25f);
    EXPECT_EQ(all[1].sensors.accelerometerG[2], 0.98f);
    EXPECT_EQ(all[1].sensors.magnetometerUt[2], 40.0f);
    EXPECT_EQ(all[1].sensors.barometerHpa, 1013.25f);
    ASSERT_EQ(all[2].kind, ngimu::Message::Kind::Quaternion);
    EXPECT_EQ(all[2].quaternion.timeTag, tag + 1);  // the inner bundle's
    EXPECT_EQ(all[2].quaternion.q[2], -0.5f);
}

// What we write (the simulated NGIMU), oscpack reads.
TEST(NgimuOsc, OscpackReadsWhatWeWrite) {
    std::vector<std::uint8_t> out;
    ngimu::SensorsMessage sensors{0, {1, 2, 3}, {0.1f, 0.2f, 0.3f}, {4, 5, 6}, 1000};
    ngimu::appendBundle(out, 0x0000'0007'8000'0000ULL, &sensors, {0, {0.25f, -0.5f, 0.75f, 0.125f}});
    const osc::ReceivedPacket packet(reinterpret_cast<const char*>(out.data()), static_cast<osc::osc_bundle_element_size_t>(out.size()));
    ASSERT_TRUE(packet.IsBundle());
    const osc::ReceivedBundle bundle(packet);
    EXPECT_EQ(bundle.TimeTag(), 0x0000'0007'8000'0000ULL);
    ASSERT_EQ(bundle.ElementCount(), 2u);
    auto element = bundle.ElementsBegin();
    const osc::ReceivedMessage first(*element++);
    EXPECT_STREQ(first.AddressPattern(), "/sensors");
    EXPECT_STREQ(first.TypeTags(), "ffffffffff");
    auto a = first.ArgumentsBegin();
    for (float expected : {1.f, 2.f, 3.f, 0.1f, 0.2f, 0.3f, 4.f, 5.f, 6.f, 1000.f}) EXPECT_EQ((a++)->AsFloat(), expected);
    const osc::ReceivedMessage second(*element);
    EXPECT_STREQ(second.AddressPattern(), "/quaternion");
    auto q = second.ArgumentsBegin();
    for (float expected : {0.25f, -0.5f, 0.75f, 0.125f}) EXPECT_EQ((q++)->AsFloat(), expected);
}

// Malformed packets are refused with a reason, never read past their end.
TEST(NgimuOsc, MalformedPacketsAreRefused) {
    std::vector<std::uint8_t> good;
    ngimu::appendBundle(good, 1ULL << 32, nullptr, {0, {1, 0, 0, 0}});
    std::vector<ngimu::Message> all;
    const char* why = nullptr;
    decodeOne(good.data(), good.size(), all, why);
    ASSERT_EQ(why, nullptr);
    ASSERT_EQ(all.size(), 1u);
    struct Case {
        std::vector<std::uint8_t> bytes;
        const char* error;
    };
    std::vector<Case> cases;
    cases.push_back({std::vector<std::uint8_t>(good.begin(), good.end() - 4), "longer than its bundle"});
    cases.push_back({std::vector<std::uint8_t>(good.begin(), good.end() - 1), "multiple of 4"});
    std::vector<std::uint8_t> bare(good.begin() + 20, good.end());  // the message without its bundle
    cases.push_back({bare, "outside a bundle"});
    std::vector<std::uint8_t> immediately = good;
    immediately[15] = 1, immediately[11] = 0;  // time tag 1: OSC's "immediately", no device time
    cases.push_back({immediately, "immediately"});
    std::vector<std::uint8_t> threeFloats = good;
    threeFloats[20 + 12 + 4] = 'i';  // ",ffff" -> ",fffi"
    cases.push_back({threeFloats, "not of 4 floats"});
    std::vector<std::uint8_t> unterminated = {'/', 'q', 'u', 'a'};
    cases.push_back({unterminated, "not terminated"});
    std::vector<std::uint8_t> deep;
    for (int k = 0; k < 12; ++k) {  // bundles in bundles
        std::vector<std::uint8_t> outer = {'#', 'b', 'u', 'n', 'd', 'l', 'e', 0, 0, 0, 0, 1, 0, 0, 0, 0};
        const auto n = static_cast<std::uint32_t>(deep.size());
        if (!deep.empty()) {
            for (int s = 24; s >= 0; s -= 8) outer.push_back(static_cast<std::uint8_t>(n >> s));
            outer.insert(outer.end(), deep.begin(), deep.end());
        }
        deep = outer;
    }
    cases.push_back({deep, "nested too deep"});
    for (const Case& c : cases) {
        decodeOne(c.bytes.data(), c.bytes.size(), all, why);
        ASSERT_NE(why, nullptr) << c.error;
        EXPECT_NE(std::string(why).find(c.error), std::string::npos) << why;
    }
}

}  // namespace
}  // namespace rtmsk
