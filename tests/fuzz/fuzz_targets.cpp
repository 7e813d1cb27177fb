// libFuzzer harnesses, one per reader, selected by FUZZ_<NAME> (see
// tests/fuzz/CMakeLists.txt and tests/fuzz/run.sh). Each feeds arbitrary
// bytes to a reader of untrusted input; a clear rtmsk::Error (or any
// std::exception) is the expected answer to garbage, anything else (a crash,
// a sanitizer report, a hang) is a bug.
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include "io/c3d_io.hpp"
#include "io/table_io.hpp"
#include "io/trc_io.hpp"
#include "multibody/geometry_path.hpp"
#include "multibody/kinematics.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "parsers/setup/external_loads_setup.hpp"
#include "parsers/setup/id_setup.hpp"
#include "parsers/setup/imu_setup.hpp"
#include "parsers/setup/ik_setup.hpp"
#include "parsers/setup/scale_setup.hpp"
#include "parsers/setup/analyze_setup.hpp"
#include "pipeline/config.hpp"
#include "plugins/host/sample_check.hpp"
#include "plugins/natnet/natnet_protocol.hpp"
#include "plugins/ngimu/ngimu_protocol.hpp"
#include "plugins/qualisys/qtm_protocol.hpp"
#include "plugins/ximu3/ximu3_protocol.hpp"

#if !defined(FUZZ_OSIM) && !defined(FUZZ_SAMPLE) && !defined(FUZZ_QTM) && !defined(FUZZ_NATNET) && !defined(FUZZ_XIMU3) && !defined(FUZZ_NGIMU)
namespace {
// The readers take paths: the input goes to a per-process temporary file.
std::string writeInput(const std::uint8_t* data, std::size_t size, const char* suffix) {
    static const std::string path = "/tmp/rtmsk_fuzz_" + std::to_string(getpid()) + suffix;
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (size) std::fwrite(data, 1, size, f);
    std::fclose(f);
    return path;
}
}  // namespace
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    try {
#if defined(FUZZ_TRC)
        rtmsk::readTrc(writeInput(data, size, ".trc"));
#elif defined(FUZZ_TABLE)
        const std::string path = writeInput(data, size, ".sto");
        try { rtmsk::readQuaternionTable(path); } catch (const std::exception&) {}
        rtmsk::readTable(path).requireIncreasingTime();
#elif defined(FUZZ_C3D)
        rtmsk::readC3d(writeInput(data, size, ".c3d"));
#elif defined(FUZZ_OSIM)
        // Loaded, then every path (wraps included) in the default pose: what a
        // model file says about wrap objects reaches the wrapping geometry.
        const rtmsk::Model model = rtmsk::loadOsimModelFromString(std::string(reinterpret_cast<const char*>(data), size), "fuzz.osim");
        rtmsk::KinematicsData kinematics(model);
        const Eigen::VectorXd q = model.getDefaultQ();
        rtmsk::calcPositionKinematics(model, kinematics, q, false);
        for (const auto& path : model.paths) (void)rtmsk::calcPathLength(model, path, kinematics, q);
#elif defined(FUZZ_SETUP)
        const std::string path = writeInput(data, size, ".xml");
        try { rtmsk::readIkSetup(path); } catch (const std::exception&) {}
        try { rtmsk::readIkTaskSet(path); } catch (const std::exception&) {}
        try { rtmsk::readIdSetup(path); } catch (const std::exception&) {}
        try { rtmsk::readScaleSetup(path); } catch (const std::exception&) {}
        try { rtmsk::readScaleSet(path); } catch (const std::exception&) {}
        try { rtmsk::readStaticOptimizationSetup(path); } catch (const std::exception&) {}
        try { rtmsk::readActuators(path); } catch (const std::exception&) {}
        try { rtmsk::readImuPlacerSetup(path); } catch (const std::exception&) {}
        try { rtmsk::readImuIkSetup(path); } catch (const std::exception&) {}
        rtmsk::readExternalLoads(path);
#elif defined(FUZZ_TOML)
        rtmsk::pipeline::readPipelineConfig(writeInput(data, size, ".toml"));
#elif defined(FUZZ_SAMPLE)
        // A driver's sample: 2 markers and 1 plate, then the time, from the bytes.
        double values[16] = {};
        std::memcpy(values, data, std::min(size, sizeof values));
        // The same bytes' values as 2 orientations (values 6..13, overlapping the plate: any bytes).
        rtmsk::plugins::SampleCheck check(2, 1, 2);
        rtmsk_driver_sample s{};
        s.struct_size = sizeof s;
        s.device_time_s = values[15];
        s.markers = size > 1 && (data[0] & 1) ? values : nullptr;
        s.plates = size > 1 && (data[0] & 2) ? values + 6 : nullptr;
        s.orientations = size > 1 && (data[0] & 4) ? values + 6 : nullptr;
        for (int k = 0; k < 3; ++k)
            if (check.accept(s)) {
                for (int i = 0; i < 6; ++i)
                    if (!(std::isnan(check.getMarkers()[i]) || std::abs(check.getMarkers()[i]) <= rtmsk::plugins::SampleCheck::kAbsurdCoordinate))
                        __builtin_trap();  // an absurd value got through
                for (int q = 0; q < 2; ++q) {
                    const double* o = check.getOrientations() + 4 * q;
                    const double norm = std::sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2] + o[3] * o[3]);
                    if (!std::isnan(o[0]) && !(std::abs(norm - 1) < 1e-12)) __builtin_trap();  // a non-rotation got through
                }
            }
#elif defined(FUZZ_QTM)
        // A QTM data packet's payload, and the same bytes as parameter XML.
        static rtmsk::qtm::Frame frame;
        rtmsk::qtm::decodeData(data, size, frame);
        rtmsk::qtm::Parameters p;
        rtmsk::qtm::parseParameters(std::string(reinterpret_cast<const char*>(data), size), p, "fuzz.xml");
#elif defined(FUZZ_NATNET)
        // A NatNet message payload in every version, as a frame, model definitions and server info.
        static rtmsk::natnet::Frame frame;
        for (const char* v : {"3.0", "3.1", "4.0", "4.1"}) {
            rtmsk::natnet::decodeFrame(data, size, rtmsk::natnet::parseVersion(v), frame);
            rtmsk::natnet::ModelDefs defs;
            rtmsk::natnet::decodeModelDefs(data, size, rtmsk::natnet::parseVersion(v), defs);
        }
        rtmsk::natnet::ServerInfo info;
        rtmsk::natnet::decodeServerInfo(data, size, info);
#elif defined(FUZZ_XIMU3)
        // x-IMU3 bytes as UDP datagrams of every size the first byte picks, through one decoder
        // (messages span datagrams), and each value decoded must be what a float can be.
        static rtmsk::ximu3::Decoder decoder;
        decoder.reset();
        const std::size_t chunk = size ? 1 + data[0] % 64 : 1;
        std::size_t decoded = 0;
        for (std::size_t at = 0; at < size; at += chunk)
            decoder.process(data + at, std::min(chunk, size - at), [&](const rtmsk::ximu3::Message&) { ++decoded; }, [](const char* why) {
                if (!why || !*why) std::abort();  // a refusal always says why
            });
        if (decoded > size) std::abort();  // every message needs at least its terminator
#elif defined(FUZZ_NGIMU)
        // An NGIMU datagram: an OSC packet, bundles nested as they come.
        std::size_t decoded = 0;
        rtmsk::ngimu::decodePacket(data, size, [&](const rtmsk::ngimu::Message&) { ++decoded; });
        if (decoded > size / 4) std::abort();  // every message needs at least its 4-byte address
#endif
    } catch (const std::exception&) {
    }
    return 0;
}
