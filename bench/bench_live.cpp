// Live drivers over loopback.
//  (a) Decode cost per frame: a QTM Data packet of walking2.c3d (44 markers,
//      2 plates, Force with every analog sample) and the real Motive 2.1
//      frames of traffic.pcapng (NatNet 3.0), plus that frame re-encoded as
//      NatNet 4.1. Same-run baseline: copying the packet's bytes.
//  (b) Packet arrival to the IK queue, in `rtmsk run` (acquisition's
//      arrived -> acquired span; the frame is queued right after it), with
//      `rtmsk simulate qtm|natnet` serving walking2.c3d at 200 Hz and 1 kHz
//      into IK + ID of Rajagopal 2016 (2 IK workers). Also the scheduled ->
//      arrived span (the clock alignment's jitter above the floor) and end to
//      end. Same-run baseline: `rtmsk probe` on the same stream, the driver
//      alone in its process (arrival to delivery).
//   bench_live [--seconds 10] [--only decode|latency]
#include <algorithm>
#include <chrono>
#include <cstring>
#include <fstream>
#include <vector>

#include "bench_support.hpp"
#include "io/c3d_io.hpp"
#include "machine_info.hpp"
#include "plugins/natnet/natnet_protocol.hpp"
#include "plugins/natnet/pcap_file.hpp"
#include "plugins/qualisys/qtm_protocol.hpp"
#include "plugins/qualisys/qtm_simulator.hpp"

namespace {

using Clock = std::chrono::steady_clock;

struct Percentiles {
    double p50, p99;
};
Percentiles percentiles(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return {v[v.size() / 2], v[static_cast<std::size_t>(0.99 * static_cast<double>(v.size() - 1))]};
}

// ns per call of `decode` over batches of 1000 calls; the batches give the percentiles.
template <class F>
Percentiles timePerCall(F&& decode) {
    std::vector<double> perCall;
    for (int batch = 0; batch < 300; ++batch) {
        const auto t0 = Clock::now();
        for (int i = 0; i < 1000; ++i) decode();
        perCall.push_back(std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / 1000);
    }
    return percentiles(perCall);
}

void reportDecode(const char* what, std::size_t bytes, const Percentiles& decode, const Percentiles& copy) {
    std::printf("  %-50s %6zu B  decode p50 %7.1f ns  p99 %7.1f ns   copy p50 %6.1f ns   ratio %5.1fx\n", what, bytes, decode.p50, decode.p99,
                copy.p50, decode.p50 / copy.p50);
}

template <class F>
void benchDecode(const char* what, const std::vector<std::uint8_t>& packet, F&& decode) {
    std::vector<std::uint8_t> into(packet.size());
    const Percentiles copy = timePerCall([&] {
        std::memcpy(into.data(), packet.data(), packet.size());
        asm volatile("" : : "r"(into.data()) : "memory");
    });
    reportDecode(what, packet.size(), timePerCall(decode), copy);
}

void runDecode(const std::string& data) {
    std::printf("\n(a) decode per frame (single thread, packets in cache)\n");
    const rtmsk::C3dTrial trial = rtmsk::readC3d(data + "/opensim-core/OpenSim/Tests/shared/walking2.c3d");
    rtmsk::qtm::SimulatorOptions o;
    o.port = 0;
    rtmsk::qtm::Simulator sim(trial, o);
    std::vector<float> xyz, forces;
    sim.calcFrame(600, xyz, forces);
    std::vector<std::uint8_t> qtmPacket;
    const auto markers = static_cast<std::uint32_t>(xyz.size() / 3), plates = static_cast<std::uint32_t>(trial.plates.size());
    rtmsk::qtm::appendDataPacket(qtmPacket, 2'400'000, 600, xyz.data(), markers, nullptr, forces.data(), plates, sim.getSamplesPerFrame(), 0,
                                 false);
    rtmsk::qtm::Frame qf;
    qf.reserve(markers, plates);
    const std::string label = "QTM 3D + Force (" + std::to_string(markers) + " markers, " + std::to_string(plates) + " plates x " +
                              std::to_string(sim.getSamplesPerFrame()) + " samples)";
    benchDecode(label.c_str(), qtmPacket, [&] {
        if (rtmsk::qtm::decodeData(qtmPacket.data() + 8, qtmPacket.size() - 8, qf)) std::abort();
    });

    std::vector<std::vector<std::uint8_t>> motive;
    for (auto& g : rtmsk::natnet::readUdpDatagrams(data + "/devices/natnet/traffic.pcapng"))
        if (g.payload.size() > 4 && g.payload[0] == rtmsk::natnet::kFrameOfData) motive.push_back(std::move(g.payload));
    if (motive.empty()) std::abort();
    rtmsk::natnet::Frame nf;
    std::size_t k = 0;
    const rtmsk::natnet::Version v30{3, 0}, v41{4, 1};
    std::size_t bytes = 0;
    for (const auto& m : motive) bytes += m.size();
    std::vector<std::uint8_t> mean(bytes / motive.size());
    benchDecode("NatNet 3.0, every frame of the Motive capture", mean, [&] {
        const auto& m = motive[k++ % motive.size()];
        if (rtmsk::natnet::decodeFrame(m.data() + 4, m.size() - 4, v30, nf)) std::abort();
    });
    std::vector<std::uint8_t> as41;
    if (rtmsk::natnet::decodeFrame(motive[motive.size() / 2].data() + 4, motive[motive.size() / 2].size() - 4, v30, nf)) std::abort();
    rtmsk::natnet::appendFrame(as41, nf, v41);
    benchDecode("NatNet 4.1, a capture frame re-encoded", as41, [&] {
        if (rtmsk::natnet::decodeFrame(as41.data() + 4, as41.size() - 4, v41, nf)) std::abort();
    });
}

std::string writeLiveConfig(const std::string& data, const std::string& driver, int port, long long frames) {
    const std::string path = "/tmp/rtmsk_bench_live_" + driver + ".toml";
    std::ofstream(path) << "instance = \"benchlive\"\n[model]\nfile = \"" << data << "/opensim-models/Models/Rajagopal/Rajagopal2016.osim\"\n"
                        << "[ik]\nworkers = 2\naccuracy = 1e-5\n[driver]\nplugin = \"" << RTMSK_PLUGIN_DIR << "/rtmsk_driver_" << driver
                        << ".so\"\n[driver.options]\naxes = \"x,z,-y\"\nmax_frames = " << frames << "\n"
                        << (driver == "qualisys" ? "port = " + std::to_string(port) + "\n"
                                                 : "command_port = " + std::to_string(port) + "\nconnection = \"unicast\"\n")
                        << "[loads]\nbodies = " << (driver == "qualisys" ? "[\"calcn_r\", \"calcn_l\"]" : "[]")
                        << "\n[filter]\ncutoff_hz = 6\n[channels]\ncapacity = 4096\n[output]\ndirectory = \"/tmp/rtmsk_bench_live_out\"\n";
    return path;
}

void runLatency(const std::string& data, double seconds) {
    std::printf("\n(b) packet arrival -> IK queue in `rtmsk run` (Rajagopal 2016, 2 IK workers, walking2.c3d served over loopback), us\n");
    std::printf("  %-8s %6s | %-21s | %-21s | %-5s | %-21s | %-21s | %s\n", "driver", "rate", "arrival->queue p50/p99", "alone (probe) p50/p99",
                "ratio", "scheduled->arrived", "end to end p50/p99", "acquired/dropped/lost/device lost");
    const std::string c3d = data + "/opensim-core/OpenSim/Tests/shared/walking2.c3d";
    int port = 46100;
    for (const char* device : {"qtm", "natnet"})
        for (double rate : {200.0, 1000.0}) {
            const std::string driver = std::string(device) == "qtm" ? "qualisys" : "natnet";
            ++port;
            const std::string serve = std::string(RTMSK_EXE) + " simulate " + device + " --c3d " + c3d + " --port " + std::to_string(port) +
                                      " --rate " + std::to_string(rate) + " --seconds " + std::to_string(2 * seconds + 6) + " > /dev/null 2>&1 & sleep 0.5; ";
            const std::string probe = std::string(RTMSK_EXE) + " probe --quiet --plugin " + driver + " --seconds " + std::to_string(seconds) +
                                      (driver == "qualisys" ? " --option port=" : " --option connection=unicast --option command_port=") +
                                      std::to_string(port) + " 2>&1; ";
            const auto frames = static_cast<long long>(rate * seconds);
            // The simulator in the background, the probe alone, then the pipeline on the same stream (its status is the line's).
            const std::string out = rtmsk::bench::runOrExit(serve + probe + std::string(RTMSK_EXE) + " run " +
                                                            writeLiveConfig(data, driver, port, frames) + " --overwrite; status=$?; wait; exit $status");
            const rtmsk::bench::SpanRow queue = rtmsk::bench::findSpan(out, "arrived_to_acquired");
            const rtmsk::bench::SpanRow late = rtmsk::bench::findSpan(out, "scheduled_to_arrived");
            const rtmsk::bench::SpanRow e2e = rtmsk::bench::findSpan(out, "end_to_end");
            const double aloneP50 = rtmsk::bench::findNumber(out, "packet arrival to delivery \\(us\\): p50 ([0-9.]+)");
            const double aloneP99 = rtmsk::bench::findNumber(out, "packet arrival to delivery \\(us\\): p50 [0-9.]+  p99 ([0-9.]+)");
            std::printf("  %-8s %6.0f | %9.1f %9.1f   | %9.1f %9.1f   | %5.1f | %9.1f %9.1f   | %9.1f %9.1f   | %.0f/%.0f/%.0f/%.0f\n",
                        driver.c_str(), rate, queue.p50, queue.p99, aloneP50, aloneP99, queue.p50 / aloneP50, late.p50, late.p99, e2e.p50, e2e.p99,
                        rtmsk::bench::findNumber(out, "frames acquired ([0-9]+)"),
                        rtmsk::bench::findNumber(out, "dropped at acquisition \\(IK behind\\) ([0-9]+)"),
                        rtmsk::bench::findNumber(out, "lost in the pipeline ([0-9]+)"),
                        rtmsk::bench::findNumber(out, "reports lost \\(frame-number gaps, broken packets\\) ([0-9]+)"));
            std::fflush(stdout);
        }
    std::printf("  (arrival->queue: the driver's recv to acquisition's stamp, just before the frame is published to the IK workers;\n"
                "   ratio: its p50 over the driver alone in its own process, same stream: what the pipeline's load costs acquisition)\n");
}

}  // namespace

int main(int argc, char** argv) {
    const rtmsk::bench::CommandLine args(argc, argv, "the live drivers: packet decoding, and packet arrival to the IK queue inside rtmsk run",
                                         {{"--seconds", "10", "seconds per latency run"}, {"--only", "", "decode or latency (none: both)"}});
    const double seconds = args.getNumber("--seconds");
    const std::string only = args.getChoice("--only", {"", "decode", "latency"});
    args.begin();
    const std::string data = rtmsk::bench::findDataDir();
    if (only != "latency") runDecode(data);
    if (only != "decode") runLatency(data, seconds);
    return 0;
}
