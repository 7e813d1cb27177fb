// rtmsk simulate qtm|natnet|ximu3|ngimu: a recorded trial served as the vendor's
// server (or devices) would stream it live, for tests, demos and labs
// without the hardware.
#include <csignal>
#include <cstdio>
#include <thread>
#include <type_traits>

#include "cli.hpp"
#include "common/error.hpp"
#include "common/text.hpp"
#include "io/c3d_io.hpp"
#include "io/table_io.hpp"
#include "plugins/natnet/natnet_simulator.hpp"
#include "plugins/qualisys/qtm_simulator.hpp"
#include "plugins/imu_udp/imu_simulator.hpp"

namespace rtmsk::cli {

namespace {
std::atomic<bool> gStop{false};
void onSignal(int) { gStop = true; }

double parsePositive(const Flags& f, const std::string& key, double fallback) {
    if (!f.has(key)) return fallback;
    double v = 0;
    if (!text::parseDoubleToken(f.get(key), v) || !(v > 0)) throw Error("--" + key + " needs a positive number, got '" + f.get(key) + "'");
    return v;
}
std::uint16_t parsePort(const Flags& f, std::uint16_t fallback) {
    if (!f.has("port")) return fallback;
    double v = 0;
    if (!text::parseDoubleToken(f.get("port"), v) || v < 0 || v > 65535 || v != static_cast<int>(v))
        throw Error("--port needs a port number from 0 to 65535, got '" + f.get("port") + "'");
    return static_cast<std::uint16_t>(v);
}

// Runs `serve` until Ctrl-C, SIGTERM or --seconds.
template <class Server>
int serveUntilStopped(Server& server, double seconds) {
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    std::thread timer;
    if (seconds > 0)
        timer = std::thread([seconds] {
            for (double t = 0; t < seconds && !gStop; t += 0.05) std::this_thread::sleep_for(std::chrono::milliseconds(50));
            gStop = true;
        });
    server.run(gStop);
    if (timer.joinable()) timer.join();
    if constexpr (std::is_same_v<Server, plugins::ImuSimulator>)
        std::fprintf(stderr, "simulate: stopped after sending %llu samples per sensor\n", static_cast<unsigned long long>(server.getSamplesServed()));
    else
        std::fprintf(stderr, "simulate: stopped after serving %llu frames\n", static_cast<unsigned long long>(server.getFramesServed()));
    return 0;
}
}  // namespace

int runSimulate(const Flags& f) {
    const std::string device = f.getOperand(0);
    const double seconds = f.has("seconds") ? parsePositive(f, "seconds", 0) : 0;
    if (device == "ximu3" || device == "ngimu") {
        const bool ngimu = device == "ngimu";
        const char* name = ngimu ? "NGIMU" : "x-IMU3";
        if (!f.has("orientations")) throw Error("rtmsk simulate " + device + " needs --orientations <quaternion .sto> (one " + name + " per column)");
        if (ngimu && f.has("ascii")) throw Error("--ascii applies to ximu3 (an NGIMU speaks OSC)");
        const QuaternionTable table = readQuaternionTable(f.get("orientations"));
        plugins::ImuSimulatorOptions o;
        o.protocol = ngimu ? plugins::ImuSimulatorOptions::Protocol::Ngimu : plugins::ImuSimulatorOptions::Protocol::XImu3;
        o.host = f.get("host", o.host);
        o.firstPort = parsePort(f, o.firstPort);
        o.speed = f.has("speed") ? parsePositive(f, "speed", 1) : 1;
        o.loop = !f.has("no-loop");
        if (f.has("ascii"))
            for (std::size_t k = 0; k < table.table.labels.size(); ++k) o.asciiSensors.push_back(static_cast<int>(k));
        plugins::ImuSimulator devices(table, o);
        std::fprintf(stderr,
                     "simulate: %zu %ss sending %s to %s, %s, %g Hz%s, each with its own clock; Ctrl-C stops\n"
                     "  driver: plugin = \"%s\", options sensors = \"%s\"\n",
                     devices.getNumSensors(), name, f.get("orientations").c_str(), o.host.c_str(),
                     ngimu ? "OSC bundles" : f.has("ascii") ? "ASCII messages" : "binary messages", devices.getRate() * o.speed,
                     o.loop ? ", looped" : "", device.c_str(), devices.getSensorsOption().c_str());
        return serveUntilStopped(devices, seconds);
    }
    if (!f.has("c3d")) throw Error("rtmsk simulate " + device + " needs --c3d <trial.c3d>");
    const C3dTrial trial = readC3d(f.get("c3d"));
    if (device == "qtm") {
        qtm::SimulatorOptions o;
        o.host = f.get("host", o.host);
        o.port = parsePort(f, o.port);
        o.rate = parsePositive(f, "rate", 0);
        o.loop = !f.has("no-loop");
        qtm::Simulator server(trial, o);
        std::fprintf(stderr, "simulate: serving %s as a QTM RT server on %s:%u (%zu markers, %zu plates, %g Hz%s); Ctrl-C stops\n",
                     f.get("c3d").c_str(), o.host.c_str(), server.getPort(), trial.markerNames.size(), trial.plates.size(),
                     server.getParameters().frequency, o.loop ? ", looped" : "");
        return serveUntilStopped(server, seconds);
    }
    if (device == "natnet") {
        natnet::SimulatorOptions o;
        o.host = f.get("host", o.host);
        o.commandPort = parsePort(f, o.commandPort);
        o.rate = parsePositive(f, "rate", 0);
        o.loop = !f.has("no-loop");
        o.multicastGroup = f.get("multicast", o.multicastGroup);
        if (f.has("version")) o.version = f.get("version");
        natnet::Simulator server(trial, o);
        std::fprintf(stderr, "simulate: serving %s as Motive (NatNet %s) on %s:%u, data to %s:%u (%zu markers, %g Hz%s); Ctrl-C stops\n",
                     f.get("c3d").c_str(), o.version.c_str(), o.host.c_str(), server.getCommandPort(),
                     o.multicastGroup.empty() ? "each client" : o.multicastGroup.c_str(), server.getDataPort(), trial.markerNames.size(),
                     server.getRate(), o.loop ? ", looped" : "");
        return serveUntilStopped(server, seconds);
    }
    throw Error("rtmsk simulate: unknown device '" + device + "' (known: qtm, natnet, ximu3, ngimu)");
}

}  // namespace rtmsk::cli
