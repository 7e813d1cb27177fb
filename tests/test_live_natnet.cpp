// The NatNet decoder and driver against a real Motive 2.1 / NatNet 3.0
// session (devices/natnet/traffic.pcapng) and what NaturalPoint's own
// SampleClient printed for every frame of it (SampleClient_output.txt).
#include <gtest/gtest.h>
#include <filesystem>
#include <fstream>
#include <set>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <regex>
#include <sstream>
#include <thread>

#include "io/c3d_io.hpp"
#include "io/trc_io.hpp"
#include "plugins/host/driver_host.hpp"
#include "rtmsk/driver_lab.hpp"
#include "trial/lab_trial.hpp"
#include "plugins/natnet/natnet_protocol.hpp"
#include "plugins/natnet/natnet_simulator.hpp"
#include "plugins/natnet/pcap_file.hpp"
#include "plugins/net/socket.hpp"
#include "test_support.hpp"

namespace rtmsk {
namespace {

const std::string kDriver = std::string(PLUGIN_DIR) + "/rtmsk_driver_natnet.so";
std::string capture() { return test::data("devices/natnet/traffic.pcapng"); }

// What the SampleClient printed for one frame.
struct Printed {
    double timestamp = 0, softwareLatencyMs = 0, systemLatencyMs = 0;
    std::vector<std::array<double, 3>> others;
    struct Body {
        int id = 0, valid = 0;
        double error = 0;
        std::array<double, 7> pose{};
    };
    std::vector<Body> bodies;
    struct Marker {
        int model = 0, marker = 0, occluded = 0, pcSolved = 0, modelSolved = 0;
        double size = 0;
        std::array<double, 3> pos{};
    };
    std::vector<Marker> labeled;
    int otherCount = -1, bodyCount = -1, labeledCount = -1;
};

// The SampleClient's text, other threads' lines interleaved as they were.
std::map<int, Printed> readSampleClient() {
    std::ifstream in(test::data("devices/natnet/SampleClient_output.txt"));
    std::map<int, Printed> frames;
    Printed* f = nullptr;
    std::string line;
    const std::regex labeled(R"(Labeled Marker \[ModelID=(\d+), MarkerID=(\d+), Occluded=(\d), PCSolved=(\d), ModelSolved=(\d)\] \[size=([-\d.]+)\] \[pos=([-\d.]+),([-\d.]+),([-\d.]+)\])");
    const std::regex body(R"(Rigid Body \[ID=(\d+)\s+Error=([-\d.]+)\s+Valid=(\d)\])");
    bool poseNext = false;
    while (std::getline(in, line)) {
        std::smatch m;
        if (line.rfind("FrameID : ", 0) == 0) f = &frames[std::stoi(line.substr(10))];
        if (!f) continue;
        if (line.rfind("Timestamp : ", 0) == 0) f->timestamp = std::stod(line.substr(12));
        else if (line.rfind("Software latency : ", 0) == 0) f->softwareLatencyMs = std::stod(line.substr(19));
        else if (line.rfind("System latency : ", 0) == 0) f->systemLatencyMs = std::stod(line.substr(17));
        else if (line.rfind("Other Markers [Count=", 0) == 0) f->otherCount = std::stoi(line.substr(21));
        else if (line.rfind("Other Marker ", 0) == 0) {
            std::istringstream w(line.substr(line.find(':') + 1));
            std::array<double, 3> p{};
            w >> p[0] >> p[1] >> p[2];
            f->others.push_back(p);
        } else if (line.rfind("Rigid Bodies [Count=", 0) == 0) f->bodyCount = std::stoi(line.substr(20));
        else if (std::regex_search(line, m, body)) {
            f->bodies.push_back({std::stoi(m[1]), std::stoi(m[3]), std::stod(m[2]), {}});
        } else if (line.find("\tx\ty\tz\tqx") == 0) poseNext = true;
        else if (poseNext) {
            std::istringstream w(line);
            for (double& v : f->bodies.back().pose) w >> v;
            poseNext = false;
        } else if (line.rfind("Labeled Markers [Count=", 0) == 0) f->labeledCount = std::stoi(line.substr(23));
        else if (std::regex_search(line, m, labeled)) {
            Printed::Marker k;
            k.model = std::stoi(m[1]), k.marker = std::stoi(m[2]), k.occluded = std::stoi(m[3]), k.pcSolved = std::stoi(m[4]),
            k.modelSolved = std::stoi(m[5]), k.size = std::stod(m[6]);
            for (int a = 0; a < 3; ++a) k.pos[static_cast<std::size_t>(a)] = std::stod(m[7 + a]);
            f->labeled.push_back(k);
        }
    }
    return frames;
}

// Printed with "%3.2f": equal when within half a unit of the last digit
// (ties rounded either way: Windows' printf rounds them up).
constexpr double kPrinted = 0.005 + 1e-9;

struct Decoded {
    std::vector<natnet::Frame> frames;
    std::vector<std::vector<std::uint8_t>> messages;
    natnet::ServerInfo server;
    natnet::ModelDefs defs;
};
Decoded decodeCapture() {
    Decoded d;
    const natnet::Version v{3, 0};
    for (const auto& g : natnet::readUdpDatagrams(capture())) {
        const std::uint16_t id = static_cast<std::uint16_t>(g.payload[0] | g.payload[1] << 8);
        const std::size_t size = static_cast<std::size_t>(g.payload[2] | g.payload[3] << 8);
        if (id == natnet::kFrameOfData) {
            natnet::Frame f;
            const char* why = natnet::decodeFrame(g.payload.data() + 4, size, v, f);
            EXPECT_EQ(why, nullptr) << (why ? why : "");
            d.frames.push_back(f);
            d.messages.push_back(g.payload);
        } else if (id == natnet::kServerInfo) {
            EXPECT_EQ(natnet::decodeServerInfo(g.payload.data() + 4, size, d.server), nullptr);
        } else if (id == natnet::kModelDef) {
            EXPECT_EQ(natnet::decodeModelDefs(g.payload.data() + 4, size, v, d.defs), nullptr);
        }
    }
    return d;
}

TEST(NatNetCapture, EveryFrameMatchesWhatTheSampleClientPrinted) {
    const Decoded d = decodeCapture();
    ASSERT_EQ(d.frames.size(), 518u);
    EXPECT_EQ(d.frames.front().frameNumber, 162734);
    EXPECT_EQ(d.frames.back().frameNumber, 163251);
    EXPECT_EQ(d.server.appName, "Motive");
    EXPECT_EQ(d.server.getVersion().major, 3);
    ASSERT_GT(d.server.clockFrequency, 0u);
    const auto printed = readSampleClient();
    ASSERT_EQ(printed.size(), 251u);
    std::map<int, const natnet::Frame*> byId;
    for (const auto& f : d.frames) byId[f.frameNumber] = &f;
    int compared = 0, occludedSeen = 0;
    for (const auto& [id, p] : printed) {
        ASSERT_TRUE(byId.count(id)) << "frame " << id << " printed but not in the capture";
        const natnet::Frame& f = *byId[id];
        SCOPED_TRACE("frame " + std::to_string(id));
        EXPECT_NEAR(f.timestamp, p.timestamp, kPrinted);
        const double hz = static_cast<double>(d.server.clockFrequency);
        EXPECT_NEAR((f.transmitTicks - f.dataReceivedTicks) / hz * 1e3, p.softwareLatencyMs, kPrinted);
        EXPECT_NEAR((f.transmitTicks - f.midExposureTicks) / hz * 1e3, p.systemLatencyMs, kPrinted);
        ASSERT_EQ(static_cast<int>(f.otherXyz.size() / 3), p.otherCount);
        ASSERT_EQ(p.others.size(), static_cast<std::size_t>(p.otherCount));
        for (std::size_t k = 0; k < p.others.size(); ++k)
            for (int a = 0; a < 3; ++a) EXPECT_NEAR(f.otherXyz[3 * k + static_cast<std::size_t>(a)], p.others[k][static_cast<std::size_t>(a)], kPrinted);
        ASSERT_EQ(static_cast<int>(f.rigidBodies.size()), p.bodyCount);
        for (std::size_t k = 0; k < p.bodies.size(); ++k) {
            const natnet::RigidBody& b = f.rigidBodies[k];
            EXPECT_EQ(b.id, p.bodies[k].id);
            EXPECT_EQ(b.isTrackingValid() ? 1 : 0, p.bodies[k].valid);
            EXPECT_NEAR(b.meanError, p.bodies[k].error, kPrinted);
            for (int a = 0; a < 3; ++a) EXPECT_NEAR(b.position[a], p.bodies[k].pose[static_cast<std::size_t>(a)], kPrinted);
            for (int a = 0; a < 4; ++a) EXPECT_NEAR(b.orientation[a], p.bodies[k].pose[3 + static_cast<std::size_t>(a)], kPrinted);
        }
        ASSERT_EQ(static_cast<int>(f.labeled.size()), p.labeledCount);
        ASSERT_EQ(p.labeled.size(), f.labeled.size());
        for (std::size_t k = 0; k < p.labeled.size(); ++k) {
            const natnet::LabeledMarker& m = f.labeled[k];
            const Printed::Marker& q = p.labeled[k];
            EXPECT_EQ(m.getModelId(), q.model);
            EXPECT_EQ(m.getMarkerId(), q.marker);
            EXPECT_EQ(m.isOccluded() ? 1 : 0, q.occluded);
            EXPECT_EQ(m.isPointCloudSolved() ? 1 : 0, q.pcSolved);
            EXPECT_EQ(m.isModelSolved() ? 1 : 0, q.modelSolved);
            EXPECT_NEAR(m.size, q.size, kPrinted);
            EXPECT_NEAR(m.x, q.pos[0], kPrinted);
            EXPECT_NEAR(m.y, q.pos[1], kPrinted);
            EXPECT_NEAR(m.z, q.pos[2], kPrinted);
            occludedSeen += q.occluded;
        }
        ++compared;
    }
    EXPECT_EQ(compared, 251);
    (void)occludedSeen;
    // The printed frames have no occluded marker; python_natnet's fixture from the same session does.
    const std::string occluded = test::readText(test::data("devices/natnet/mocapframe_packet_occluded_v3.bin"));
    natnet::Frame f;
    ASSERT_EQ(natnet::decodeFrame(reinterpret_cast<const std::uint8_t*>(occluded.data()) + 4, occluded.size() - 4, {3, 0}, f), nullptr);
    int flagged = 0;
    for (const auto& m : f.labeled) flagged += m.isOccluded() ? 1 : 0;
    EXPECT_GT(flagged, 0);
}

// Our encoder lays a frame out byte for byte as Motive did.
TEST(NatNetCapture, ReencodedFramesAreByteIdenticalToMotives) {
    const Decoded d = decodeCapture();
    for (std::size_t k = 0; k < d.frames.size(); ++k) {
        std::vector<std::uint8_t> out;
        natnet::appendFrame(out, d.frames[k], {3, 0});
        ASSERT_EQ(out, d.messages[k]) << "frame " << d.frames[k].frameNumber;
    }
    // And in every version we speak, a frame decodes back to itself.
    for (const char* v : {"3.1", "4.0", "4.1"}) {
        std::vector<std::uint8_t> out;
        natnet::appendFrame(out, d.frames[7], natnet::parseVersion(v));
        natnet::Frame back;
        ASSERT_EQ(natnet::decodeFrame(out.data() + 4, out.size() - 4, natnet::parseVersion(v), back), nullptr) << v;
        std::vector<std::uint8_t> again;
        natnet::appendFrame(again, back, natnet::parseVersion(v));
        EXPECT_EQ(again, out) << v;
    }
}

TEST(NatNetCapture, ModelDefinitionsNameTheLabelledMarkers) {
    const Decoded d = decodeCapture();
    ASSERT_EQ(d.defs.rigidBodies.size(), 1u);
    EXPECT_EQ(d.defs.rigidBodies[0].name, "RaceQuad");
    EXPECT_EQ(d.defs.rigidBodies[0].id, 2);
    std::string model, marker;
    ASSERT_TRUE(d.defs.findMarker(2u << 16 | 3u, model, marker));
    EXPECT_EQ(model, "RaceQuad");
    EXPECT_EQ(marker, "Marker3");
    EXPECT_FALSE(d.defs.findMarker(50007u, model, marker));  // model 0: unlabelled
}

// Force plate descriptions (model definition type 3) round-trip in 3.0 and
// 4.1; one whose corners or origin are NaN, infinite or beyond 1 km is refused
// by the decoder, so no driver turns a load by broken geometry.
TEST(NatNetProtocol, ForcePlateDescriptionsRoundTripAndBrokenGeometryIsRefused) {
    natnet::ModelDefs defs;
    defs.markerSets.push_back({"Subject", {"a", "b"}});
    natnet::ForcePlateDef plate;
    plate.id = 7;
    plate.serial = "AMTI-1";
    const float corners[12] = {0.6f, 0, 0.4f, 0, 0, 0.4f, 0, 0, 0, 0.6f, 0, 0};
    std::copy(corners, corners + 12, plate.corners);
    plate.origin[2] = -0.04f;
    plate.channels = {"Fx", "Fy", "Fz", "Mx", "My", "Mz"};
    defs.forcePlates.push_back(plate);
    for (const natnet::Version v : {natnet::Version{3, 0}, natnet::Version{4, 1}}) {
        std::vector<std::uint8_t> message;
        natnet::appendModelDefs(message, defs, v);
        natnet::ModelDefs back;
        ASSERT_EQ(natnet::decodeModelDefs(message.data() + natnet::kHeaderBytes, message.size() - natnet::kHeaderBytes, v, back), nullptr);
        ASSERT_EQ(back.forcePlates.size(), 1u);
        EXPECT_EQ(back.forcePlates[0].id, 7);
        EXPECT_EQ(back.forcePlates[0].serial, "AMTI-1");
        EXPECT_EQ(back.forcePlates[0].channels, plate.channels);
        EXPECT_EQ(back.forcePlates[0].corners[9], 0.6f);
        EXPECT_EQ(back.forcePlates[0].origin[2], -0.04f);
        for (const float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(), 5e3f}) {
            natnet::ModelDefs broken = defs;
            broken.forcePlates[0].corners[4] = bad;
            message.clear();
            natnet::appendModelDefs(message, broken, v);
            const char* why = natnet::decodeModelDefs(message.data() + natnet::kHeaderBytes, message.size() - natnet::kHeaderBytes, v, back);
            ASSERT_NE(why, nullptr) << bad;
            EXPECT_NE(std::string(why).find("corners"), std::string::npos) << why;
            broken = defs;
            broken.forcePlates[0].origin[0] = bad;
            message.clear();
            natnet::appendModelDefs(message, broken, v);
            why = natnet::decodeModelDefs(message.data() + natnet::kHeaderBytes, message.size() - natnet::kHeaderBytes, v, back);
            ASSERT_NE(why, nullptr) << bad;
            EXPECT_NE(std::string(why).find("origin"), std::string::npos) << why;
        }
    }
}

TEST(NatNetProtocol, EveryTruncationAndRandomDamageIsRefusedOrDecodedNeverACrash) {
    const Decoded d = decodeCapture();
    const auto& message = d.messages[3];
    natnet::Frame f;
    f.reserve(64, 8);
    for (std::size_t cut = 0; cut + 4 < message.size(); ++cut)
        EXPECT_NE(natnet::decodeFrame(message.data() + 4, cut, {3, 0}, f), nullptr) << cut;
    std::uint32_t seed = 1;
    for (int k = 0; k < 20000; ++k) {
        auto bytes = message;
        for (int j = 0; j < 3; ++j) {
            seed = seed * 1664525u + 1013904223u;
            bytes[4 + seed % (bytes.size() - 4)] = static_cast<std::uint8_t>(seed >> 24);
        }
        natnet::decodeFrame(bytes.data() + 4, bytes.size() - 4, {4, 1}, f);
        natnet::decodeFrame(bytes.data() + 4, bytes.size() - 4, {3, 0}, f);
    }
}

// The driver replays the capture; rtmsk probe records it as a TRC whose
// labelled markers are the SampleClient's.
TEST(NatNetDriver, ProbeOnTheCaptureWritesTheSampleClientsLabelledMarkers) {
    const std::string trc = testing::TempDir() + "natnet_probe.trc";
    const std::string command = std::string(RTMSK_EXE) + " probe --plugin natnet --option pcap=" + capture() +
                                " --option speed=0 --frames 100000 --quiet --trc " + trc + " > " + trc + ".log 2>&1";
    ASSERT_EQ(std::system(command.c_str()), 0) << test::readText(trc + ".log");
    const std::string log = test::readText(trc + ".log");
    EXPECT_NE(log.find("probe summary: 518 frames"), std::string::npos) << log;
    EXPECT_NE(log.find("device frames lost: 0"), std::string::npos) << log;
    const MarkerTrajectories t = readTrc(trc);
    ASSERT_EQ(t.names, (std::vector<std::string>{"Marker1", "Marker2", "Marker3", "Marker4", "Marker5"}));
    ASSERT_EQ(t.getNumFrames(), 518);
    const auto printed = readSampleClient();
    int compared = 0, occluded = 0;
    for (const auto& [id, p] : printed) {
        const int row = id - 162734;  // the capture's frames are consecutive (no device frame lost)
        for (const auto& m : p.labeled) {
            if (m.model != 2) continue;  // the unlabelled marker is not a TRC column
            for (int a = 0; a < 3; ++a) {
                const double v = t.xyz(row, 3 * (m.marker - 1) + a);
                if (m.occluded) EXPECT_TRUE(std::isnan(v)) << "occluded marker passed on";
                else EXPECT_NEAR(v, m.pos[static_cast<std::size_t>(a)], kPrinted) << "frame " << id;
            }
            occluded += m.occluded;
            ++compared;
        }
    }
    EXPECT_EQ(compared, 251 * 5);
    (void)occluded;
}

// Motive simulated on this host for the length of a scope, and a driver
// host connected to it by unicast.
struct SimulatedMotive {
    natnet::Simulator sim;
    std::atomic<bool> stop{false};
    std::thread server;
    SimulatedMotive(const C3dTrial& trial, const natnet::SimulatorOptions& o) : sim(trial, o), server([this] { sim.run(stop); }) {}
    ~SimulatedMotive() {
        stop = true;
        server.join();
    }
    void configureDriver(plugins::DriverHost& d) const {
        d.configure("command_port", std::to_string(sim.getCommandPort()));
        d.configure("connection", "unicast");
    }
};

TEST(NatNetDriver, SimulatedMotiveDeliversTheC3dMarkersInEveryVersion) {
    const C3dTrial trial = readC3d(test::data("opensim-core/OpenSim/Tests/shared/walking2.c3d"));
    for (const char* version : {"3.0", "4.1"}) {
        SCOPED_TRACE(version);
        natnet::SimulatorOptions o;
        o.commandPort = 0;
        o.version = version;
        SimulatedMotive motive(trial, o);
        {
            plugins::DriverHost d(kDriver);
            motive.configureDriver(d);
            const rtmsk_driver_info& info = d.start();
            EXPECT_EQ(d.getMarkerNames(), trial.markerNames);
            ASSERT_EQ(info.num_markers, trial.markerNames.size());
            rtmsk_driver_sample s{};
            int got = 0;
            const std::uint64_t end = net::monotonicNs() + 10'000'000'000ull;
            while (got < 200 && net::monotonicNs() < end) {
                if (d.read(s, 100'000'000) != RTMSK_READ_SAMPLE) continue;
                ++got;
                const int row = static_cast<int>((s.frame_number - 1) % static_cast<std::uint64_t>(trial.getNumFrames()));
                for (std::size_t m = 0; m < trial.markerNames.size(); ++m)
                    for (int a = 0; a < 3; ++a) {
                        const double want = trial.markers(row, static_cast<Eigen::Index>(3 * m) + a) * trial.getPointUnitsToMetres();
                        const double v = s.markers[3 * m + static_cast<std::size_t>(a)];
                        if (std::isnan(want)) EXPECT_TRUE(std::isnan(v));
                        else EXPECT_NEAR(v, want, 2e-7);
                    }
            }
            EXPECT_EQ(got, 200) << d.getStatus();
            EXPECT_EQ(s.lost_frames, 0u);
        }
    }
}

// Issue 36: NatNet force plates were decoded but never delivered. Motive's
// plates (described with their corners, origin and Fx..Mz channels) reach
// the ABI as the C3D reader gives the same plates: the load on the subject,
// at the centre of pressure, in model axes, with the frame's time.
TEST(NatNetDriver, SimulatedMotiveDeliversTheC3dForcePlates) {
    const C3dTrial trial = readC3d(test::data("opensim-core/OpenSim/Tests/shared/walking2.c3d"));
    ASSERT_EQ(trial.plates.size(), 2u);
    const Eigen::Matrix3d axes = plugins::parseAxes("x,z,-y");
    const Table reference = makeGroundReactionTable(trial, axes, 20);
    for (const char* version : {"3.0", "4.1"}) {
        SCOPED_TRACE(version);
        natnet::SimulatorOptions o;
        o.commandPort = 0;
        o.version = version;
        o.rate = 500;  // twice the trial's, to cover its stance phases quickly
        SimulatedMotive motive(trial, o);
        ASSERT_EQ(motive.sim.getModelDefs().forcePlates.size(), 2u);
        {
            plugins::DriverHost d(kDriver);
            motive.configureDriver(d);
            d.configure("axes", "x,z,-y");
            const rtmsk_driver_info& info = d.start();
            ASSERT_EQ(info.num_plates, 2u);
            rtmsk_driver_sample s{};
            int got = 0, loaded = 0, sampled = 0;
            double worstForce = 0, worstPoint = 0, worstTorque = 0, worstSampleForce = 0, worstInterval = 0;
            const std::uint64_t end = net::monotonicNs() + 15'000'000'000ull;
            while (got < trial.getNumFrames() && net::monotonicNs() < end) {
                if (d.read(s, 100'000'000) != RTMSK_READ_SAMPLE) continue;
                ++got;
                ASSERT_NE(s.plates, nullptr);
                const int row = static_cast<int>((s.frame_number - 1) % static_cast<std::uint64_t>(trial.getNumFrames()));
                const Eigen::Index sample = static_cast<Eigen::Index>(row) * trial.analogPerFrame;
                for (int p = 0; p < 2; ++p) {
                    const double* load = s.plates + 9 * p;
                    const auto want = [&](int k) { return reference.data(sample, 9 * p + k); };
                    double normal = 0;
                    for (int a = 0; a < 3; ++a) {
                        worstForce = std::max(worstForce, std::abs(load[a] - want(a)));
                        normal = std::max(normal, std::abs(want(a)));
                    }
                    // ABI 1.4: the frame's every analog sample, the last the frame's own, each force as the C3D's row.
                    if (row > 0 && s.plate_sample_count == static_cast<std::uint32_t>(trial.analogPerFrame)) {
                        ++sampled;
                        worstInterval = std::max(worstInterval, std::abs(s.plate_sample_interval_s * o.rate * trial.analogPerFrame - 1));
                        for (std::uint32_t k = 0; k < s.plate_sample_count; ++k)
                            for (int a = 0; a < 3; ++a)
                                worstSampleForce = std::max(worstSampleForce, std::abs(s.plate_samples[9 * (2 * k + static_cast<std::uint32_t>(p)) + static_cast<std::uint32_t>(a)] -
                                                                                       reference.data(sample - (s.plate_sample_count - 1 - k), 9 * p + a)));
                    }
                    if (normal < 100) continue;  // near the 20 N threshold the point is ill-conditioned in float32
                    ++loaded;
                    for (int a = 0; a < 3; ++a) {
                        worstPoint = std::max(worstPoint, std::abs(load[3 + a] - want(3 + a)));
                        worstTorque = std::max(worstTorque, std::abs(load[6 + a] - want(6 + a)));
                    }
                }
            }
            std::printf("NatNet %s: %d frames, %d loaded plate samples; worst force %.2g N, point %.2g m, torque %.2g N m\n", version, got,
                        loaded, worstForce, worstPoint, worstTorque);
            EXPECT_EQ(got, trial.getNumFrames()) << d.getStatus();
            EXPECT_GT(loaded, 200);
            EXPECT_LT(worstForce, 2e-3);   // float32 channels of forces up to ~1 kN
            EXPECT_LT(worstPoint, 1e-5);   // 0.01 mm
            EXPECT_LT(worstTorque, 2e-3);
            std::printf("NatNet %s: %d plate frames of %d analog samples, worst force %.2g N, interval off by %.1e\n", version, sampled,
                        trial.analogPerFrame, worstSampleForce, worstInterval);
            EXPECT_GT(sampled, 2 * trial.getNumFrames() - 10);
            EXPECT_LT(worstSampleForce, 2e-3);
            EXPECT_LT(worstInterval, 1e-6);
        }
    }
}

// The UDP ports this process holds (from /proc/self/fd's sockets and /proc/net/udp).
std::vector<std::uint16_t> findOwnUdpPorts() {
    std::set<std::string> inodes;
    for (const auto& e : std::filesystem::directory_iterator("/proc/self/fd")) {
        std::error_code ec;
        const std::string target = std::filesystem::read_symlink(e.path(), ec).string();
        if (target.rfind("socket:[", 0) == 0) inodes.insert(target.substr(8, target.size() - 9));
    }
    std::vector<std::uint16_t> ports;
    std::ifstream udp("/proc/net/udp");
    std::string line;
    std::getline(udp, line);  // the header
    while (std::getline(udp, line)) {
        std::istringstream in(line);
        std::string slot, local, remote, state, queues, timer, retransmits, uid, timeout, inode;
        in >> slot >> local >> remote >> state >> queues >> timer >> retransmits >> uid >> timeout >> inode;
        if (inodes.count(inode)) ports.push_back(static_cast<std::uint16_t>(std::stoul(local.substr(local.find(':') + 1), nullptr, 16)));
    }
    return ports;
}

// Spoofed frames (issue 37): datagrams from another host than the server the
// command channel talks to (here 127.0.0.2, another loopback address) are
// dropped, said in the status, and never delivered.
TEST(NatNetDriver, FramesFromAnotherHostThanTheServerAreDropped) {
    const C3dTrial trial = readC3d(test::data("opensim-core/OpenSim/Tests/shared/walking2.c3d"));
    natnet::SimulatorOptions o;
    o.commandPort = 0;
    SimulatedMotive motive(trial, o);
    {
        plugins::DriverHost d(kDriver);
        motive.configureDriver(d);
        d.start();
        rtmsk_driver_sample s{};
        for (int n = 0; n < 20 && d.read(s, 1'000'000'000) != RTMSK_READ_SAMPLE; ++n) {}
        // A forged frame, numbered as no real one is, sent from another host to every UDP port here but the server's.
        natnet::Frame forged;
        forged.frameNumber = 7777777;
        std::vector<std::uint8_t> packet;
        natnet::appendFrame(packet, forged, natnet::Version{3, 0});
        const net::Fd spoofer = net::openUdp(net::resolve("127.0.0.2", 0));
        for (const std::uint16_t port : findOwnUdpPorts()) {
            if (port == motive.sim.getCommandPort()) continue;
            const net::Endpoint to = net::resolve("127.0.0.1", port);
            for (int k = 0; k < 3; ++k)
                ::sendto(spoofer.get(), packet.data(), packet.size(), 0, reinterpret_cast<const sockaddr*>(&to.address), sizeof to.address);
        }
        bool forgedSeen = false;
        for (int got = 0, n = 0; got < 30 && n < 300; ++n)
            if (d.read(s, 100'000'000) == RTMSK_READ_SAMPLE) ++got, forgedSeen = forgedSeen || s.frame_number == 7777777;
        EXPECT_FALSE(forgedSeen) << "a forged frame was delivered";
        EXPECT_NE(std::string(d.getStatus()).find("ignoring datagrams from 127.0.0.2, which is not the server"), std::string::npos) << d.getStatus();
    }
}

TEST(NatNetDriver, NoMotiveIsAClearError) {
    net::Fd holder = net::openUdp(net::resolve("127.0.0.1", 0));
    const std::uint16_t port = net::getLocalPort(holder.get());
    holder.reset();
    plugins::DriverHost d(kDriver);
    d.configure("command_port", std::to_string(port));
    d.configure("connect_timeout_s", "0.3");
    try {
        d.start();
        FAIL() << "started without a server";
    } catch (const std::exception& e) {
        EXPECT_NE(std::string(e.what()).find("no Motive (NatNet server) at 127.0.0.1:" + std::to_string(port)), std::string::npos) << e.what();
    }
    EXPECT_THROW(d.configure("version", "2.9"), std::exception);
    EXPECT_THROW(d.configure("loop", "yes"), std::exception);  // refused, not read as false
}

}  // namespace
}  // namespace rtmsk
