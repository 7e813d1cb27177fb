// rtmsk probe: "is my camera streaming?" Connects any driver plugin, prints
// what arrives (rate and jitter, markers present and missing, plate loads,
// lost device frames) and can record it as a TRC and a GRF .mot that OpenSim
// reads: a lab's way to record a session without the pipeline.
#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "cli.hpp"
#include "tools/tool_support.hpp"
#include "common/error.hpp"
#include "common/text.hpp"
#include "io/table_io.hpp"
#include "io/trc_io.hpp"
#include "plugins/host/clock_alignment.hpp"
#include "plugins/host/driver_host.hpp"
#include "plugins/net/socket.hpp"

namespace rtmsk::cli {

namespace {
std::atomic<bool> gProbeStop{false};
void onProbeSignal(int) { gProbeStop = true; }

}  // namespace

int runProbe(const Flags& f) {
    std::vector<std::pair<std::string, std::string>> options;
    for (const std::string& kv : f.getAll("option")) {
        const auto eq = kv.find('=');
        if (eq == std::string::npos || eq == 0) throw Error("--option needs key=value, got '" + kv + "'");
        options.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
    }
    if (!f.has("plugin")) throw Error("rtmsk probe needs --plugin <driver> (for example qualisys, natnet, c3d-replay, or a .so path)");
    double maxFrames = 0, seconds = 0;
    if (f.has("frames") && (!text::parseDoubleToken(f.get("frames"), maxFrames) || maxFrames < 1)) throw Error("--frames needs a positive count");
    if (f.has("seconds") && (!text::parseDoubleToken(f.get("seconds"), seconds) || !(seconds > 0))) throw Error("--seconds needs a positive number");
    if (maxFrames == 0 && seconds == 0) seconds = 10;
    const bool quiet = f.has("quiet");
    // Before the device is touched: the files asked for must be writable where they go, and no input of a replay.
    std::vector<std::string> inputs;
    for (const auto& [k, v] : options) inputs.push_back(v);
    refuseOutputsOverInputs({f.get("trc"), f.get("grf")}, inputs);

    plugins::DriverHost driver(findDriverPlugin(f.get("plugin")));
    for (const auto& [k, v] : options) driver.configure(k, v);
    const rtmsk_driver_info& info = driver.start();
    const std::vector<std::string> names = driver.getMarkerNames();
    const std::uint32_t plates = info.num_plates;
    std::printf("probe: %s %s: %zu markers, %u plates, %u orientations, nominal %g Hz\n", driver.getDescriptor().name,
                driver.getDescriptor().version, names.size(), plates, info.num_orientations, info.nominal_rate_hz);
    std::signal(SIGINT, onProbeSignal);
    std::signal(SIGTERM, onProbeSignal);

    std::vector<double> times, arrivals, latencyUs, lateUs, rows, plateRows;
    plugins::ClockAlignment clock;
    std::vector<std::uint64_t> missingCount(names.size(), 0);
    std::uint64_t lost = 0, frames = 0;
    const std::uint64_t start = net::monotonicNs();
    std::uint64_t lastReport = start;
    std::string statusSeen;
    rtmsk_driver_sample s{};
    while (!gProbeStop) {
        if (maxFrames > 0 && static_cast<double>(frames) >= maxFrames) break;
        const std::uint64_t now = net::monotonicNs();
        if (seconds > 0 && static_cast<double>(now - start) * 1e-9 >= seconds) break;
        const int rc = driver.read(s, 100'000'000);
        if (const char* st = driver.getStatus(); st && statusSeen != st) {
            statusSeen = st;
            std::printf("probe: %s\n", st);
        }
        if (rc == RTMSK_READ_END) break;
        if (rc != RTMSK_READ_SAMPLE) continue;
        const std::uint64_t got = net::monotonicNs();
        ++frames;
        times.push_back(s.device_time_s);
        arrivals.push_back(static_cast<double>(got) * 1e-9);
        if (s.arrival_ns && s.arrival_ns <= got) {
            latencyUs.push_back(static_cast<double>(got - s.arrival_ns) * 1e-3);
            clock.update(s.device_time_s, s.arrival_ns);
            if (clock.isLocked())
                lateUs.push_back((static_cast<double>(s.arrival_ns) - static_cast<double>(clock.calcHostNs(s.device_time_s))) * 1e-3);
        }
        lost = s.lost_frames;
        for (std::size_t m = 0; m < names.size(); ++m) {
            const bool present = s.markers && std::isfinite(s.markers[3 * m]) && std::isfinite(s.markers[3 * m + 1]) && std::isfinite(s.markers[3 * m + 2]);
            if (!present) ++missingCount[m];
            for (int a = 0; a < 3; ++a) rows.push_back(present ? s.markers[3 * m + static_cast<std::size_t>(a)] : NAN);
        }
        for (std::uint32_t p = 0; p < 9 * plates; ++p) plateRows.push_back(s.plates ? s.plates[p] : NAN);
        if (!quiet && got - lastReport > 1'000'000'000) {
            lastReport = got;
            std::size_t present = 0;
            for (std::size_t m = 0; m < names.size(); ++m) present += std::isfinite(s.markers[3 * m]) ? 1 : 0;
            std::printf("probe: %llu frames, %zu/%zu markers this frame", static_cast<unsigned long long>(frames), present, names.size());
            for (std::uint32_t p = 0; p < plates && s.plates; ++p)
                std::printf(", plate %u |F| %.0f N", p + 1, std::sqrt(s.plates[9 * p] * s.plates[9 * p] + s.plates[9 * p + 1] * s.plates[9 * p + 1] + s.plates[9 * p + 2] * s.plates[9 * p + 2]));
            std::printf(", %llu device frames lost\n", static_cast<unsigned long long>(lost));
        }
    }
    driver.stop();
    // The rate from the arrivals, and how regular they are.
    std::vector<double> intervals;
    for (std::size_t k = 1; k < arrivals.size(); ++k) intervals.push_back((arrivals[k] - arrivals[k - 1]) * 1e3);
    const double span = arrivals.size() > 1 ? arrivals.back() - arrivals.front() : 0;
    std::printf("\nprobe summary: %llu frames", static_cast<unsigned long long>(frames));
    if (span > 0) std::printf(" at %.2f Hz (arrivals)", static_cast<double>(arrivals.size() - 1) / span);
    if (times.size() > 1 && times.back() > times.front()) std::printf(", %.2f Hz (device clock)", static_cast<double>(times.size() - 1) / (times.back() - times.front()));
    const Percentiles interval = calcPercentiles(intervals), delivery = calcPercentiles(latencyUs), late = calcPercentiles(lateUs);
    std::printf("\n  interval between arrivals (ms): p50 %.3f  p99 %.3f  max %.3f  (jitter p99 - p50 %.3f)\n", interval.p50, interval.p99,
                interval.max, interval.p99 - interval.p50);
    if (!latencyUs.empty()) std::printf("  packet arrival to delivery (us): p50 %.1f  p99 %.1f\n", delivery.p50, delivery.p99);
    if (!lateUs.empty())
        std::printf("  device clock: %+.1f ppm against this host, %llu restarts; arrival after the scheduled time (us): p50 %.1f  p99 %.1f  "
                    "max %.1f\n",
                    clock.getDriftPpm(), static_cast<unsigned long long>(clock.getResets()), late.p50, late.p99, late.max);
    std::printf("  device frames lost: %llu\n  markers (%zu):", static_cast<unsigned long long>(lost), names.size());
    for (std::size_t m = 0; m < names.size(); ++m) std::printf(" %s", names[m].c_str());
    std::printf("\n  missing in some frames:");
    bool any = false;
    for (std::size_t m = 0; m < names.size(); ++m)
        if (missingCount[m]) std::printf(" %s (%llu)", names[m].c_str(), static_cast<unsigned long long>(missingCount[m])), any = true;
    std::printf("%s\n", any ? "" : " none");

    if (f.has("trc")) {
        MarkerTrajectories t;
        t.names = names;
        t.dataRate = info.nominal_rate_hz > 0 ? info.nominal_rate_hz : (span > 0 ? (arrivals.size() - 1) / span : 0);
        t.time = Eigen::Map<const Eigen::VectorXd>(times.data(), static_cast<Eigen::Index>(times.size()));
        t.xyz = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(rows.data(), static_cast<Eigen::Index>(frames),
                                                                                                      static_cast<Eigen::Index>(3 * names.size()));
        writeTrc(f.get("trc"), t);
        std::printf("  wrote %s\n", f.get("trc").c_str());
    }
    if (f.has("grf")) {
        if (plates == 0) throw Error("--grf: the driver delivers no force plates");
        Table g;
        g.title = "GroundReactionForces";
        // OpenSim's GRF labels: per plate force, point, torque; ExternalLoads names them.
        for (std::uint32_t p = 0; p < plates; ++p) {
            const std::string n = std::to_string(p + 1) + "_ground_";
            for (const char* q : {"force_v", "force_p", "torque_"})
                for (const char* a : {"x", "y", "z"}) g.labels.push_back(n + q + a);
        }
        g.time = Eigen::Map<const Eigen::VectorXd>(times.data(), static_cast<Eigen::Index>(times.size()));
        g.data = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(plateRows.data(), static_cast<Eigen::Index>(frames),
                                                                                                       static_cast<Eigen::Index>(9 * plates));
        writeTable(f.get("grf"), g);
        std::printf("  wrote %s (columns <plate>_ground_force_v*, _force_p*, _torque_*: the load on the subject, model axes)\n", f.get("grf").c_str());
    }
    return frames > 0 ? 0 : 1;
}

}  // namespace rtmsk::cli
