#include "plugins/natnet/natnet_simulator.hpp"

#include <arpa/inet.h>
#include <sys/socket.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "plugins/net/socket.hpp"

namespace rtmsk::natnet {

namespace {
constexpr std::uint64_t kClockHz = 10'000'000;  // the server clock of the frames' tick stamps
constexpr std::int32_t kSubjectId = 1;
}  // namespace

Simulator::Simulator(const C3dTrial& trial, const SimulatorOptions& options)
    : trial_(trial), options_(options), version_(parseVersion(options.version)) {
    if (trial.getNumFrames() == 0) throw std::runtime_error(trial.sourceFile + ": no frames to serve");
    rate_ = options.rate > 0 ? options.rate : trial.pointRate;
    toMetres_ = trial.getPointUnitsToMetres();
    defs_.rigidBodies.push_back({"Subject", kSubjectId, -1});
    defs_.markerSets.push_back({"Subject", trial.markerNames});
    MarkerSetDef all{"all", {}};
    for (std::size_t k = 0; k < trial.markerNames.size(); ++k) all.markers.push_back("Subject_" + std::to_string(k + 1));
    defs_.markerSets.push_back(all);
    // The C3D's plates as Motive describes its own: corners in world
    // coordinates (metres), the transducer origin, calibrated Fx..Mz.
    for (std::size_t p = 0; p < trial.plates.size(); ++p) {
        const C3dForcePlate& c = trial.plates[p];
        ForcePlateDef d;
        d.id = static_cast<std::int32_t>(p + 1);
        d.serial = "C3D-" + std::to_string(p + 1);
        d.width = static_cast<float>((c.corners[0] - c.corners[1]).norm() * toMetres_);
        d.length = static_cast<float>((c.corners[0] - c.corners[3]).norm() * toMetres_);
        for (int a = 0; a < 3; ++a) d.origin[a] = static_cast<float>(c.origin[a] * toMetres_);
        for (int k = 0; k < 12; ++k) d.calibration[13 * k] = 1.f;
        for (int k = 0; k < 4; ++k)
            for (int a = 0; a < 3; ++a) d.corners[3 * k + a] = static_cast<float>(c.corners[static_cast<std::size_t>(k)][a] * toMetres_);
        d.plateType = c.type;
        d.channelDataType = 0;  // calibrated
        d.channels = {"Fx", "Fy", "Fz", "Mx", "My", "Mz"};
        defs_.forcePlates.push_back(d);
    }
    info_.appName = "Motive";
    info_.appVersion[0] = 2, info_.appVersion[1] = 1;
    info_.natnetVersion[0] = static_cast<std::uint8_t>(version_.major), info_.natnetVersion[1] = static_cast<std::uint8_t>(version_.minor);
    info_.clockFrequency = kClockHz;
    info_.dataPort = options.dataPort;
    info_.multicast = !options.multicastGroup.empty();
    if (info_.multicast) {
        in_addr a{};
        if (inet_pton(AF_INET, options.multicastGroup.c_str(), &a) != 1) throw std::invalid_argument("multicast group '" + options.multicastGroup + "'");
        std::memcpy(info_.multicastGroup, &a, 4);
    }
    command_ = net::openUdp(net::resolve(options.host, options.commandPort));
    commandPort_ = net::getLocalPort(command_.get());
    data_ = net::openUdp(net::resolve(options.host, 0));
}

void Simulator::makeFrame(std::uint64_t k, Frame& f) const {
    f.clear();
    const int n = trial_.getNumFrames();
    const int row = static_cast<int>(k % static_cast<std::uint64_t>(n));
    f.frameNumber = static_cast<std::int32_t>(k + 1);
    for (std::size_t m = 0; m < trial_.markerNames.size(); ++m) {
        LabeledMarker lm;
        lm.id = static_cast<std::uint32_t>(kSubjectId) << 16 | static_cast<std::uint32_t>(m + 1);
        const double x = trial_.markers(row, static_cast<Eigen::Index>(3 * m)), y = trial_.markers(row, static_cast<Eigen::Index>(3 * m + 1)),
                     z = trial_.markers(row, static_cast<Eigen::Index>(3 * m + 2));
        const bool seen = std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
        lm.x = seen ? static_cast<float>(x * toMetres_) : 0.f;
        lm.y = seen ? static_cast<float>(y * toMetres_) : 0.f;
        lm.z = seen ? static_cast<float>(z * toMetres_) : 0.f;
        lm.size = 0.014f;
        lm.params = static_cast<std::int16_t>(seen ? 0x0a : 0x09);  // point-cloud solved, has model; or occluded
        lm.residual = seen ? 0.0002f : 0.f;
        f.labeled.push_back(lm);
        if (seen) f.otherXyz.insert(f.otherXyz.end(), {lm.x, lm.y, lm.z});
    }
    // Each plate's samples since the last frame, ending with the one taken
    // with the markers: force and moment about the transducer, plate frame.
    const double m = toMetres_;
    for (std::size_t p = 0; p < trial_.plates.size(); ++p) {
        const C3dForcePlate& plate = trial_.plates[p];
        const Eigen::Matrix3d labToPlate = plate.plateToLab.transpose();
        const std::uint32_t firstChannel = static_cast<std::uint32_t>(f.channels.size());
        const int perFrame = std::max(1, trial_.analogPerFrame);
        for (int channel = 0; channel < 6; ++channel) f.channels.push_back({static_cast<std::uint32_t>(f.samples.size() + static_cast<std::size_t>(channel * perFrame)), static_cast<std::uint32_t>(perFrame)});
        f.samples.resize(f.samples.size() + static_cast<std::size_t>(6 * perFrame));
        for (int s = 0; s < perFrame; ++s) {
            const int sample = std::max(0, row * trial_.analogPerFrame - (perFrame - 1 - s));
            const C3dPlateSample w = calcPlateSample(plate, trial_.analog.row(sample));
            const Eigen::Vector3d force = labToPlate * w.force;
            const Eigen::Vector3d momentAtTransducer = labToPlate * w.momentAtCenter * m - force.cross(plate.origin * m);
            for (int a = 0; a < 3; ++a) {
                f.samples[f.channels[firstChannel + static_cast<std::uint32_t>(a)].first + static_cast<std::uint32_t>(s)] = static_cast<float>(force[a]);
                f.samples[f.channels[firstChannel + 3 + static_cast<std::uint32_t>(a)].first + static_cast<std::uint32_t>(s)] = static_cast<float>(momentAtTransducer[a]);
            }
        }
        f.forcePlates.push_back({static_cast<std::int32_t>(p + 1), {firstChannel, 6}});
    }
    f.timestamp = static_cast<double>(k) / rate_;
    f.midExposureTicks = static_cast<std::uint64_t>(std::llround(static_cast<double>(k) / rate_ * kClockHz)) + kClockHz;
    f.dataReceivedTicks = f.midExposureTicks + kClockHz / 500;  // 2 ms in the cameras
    f.transmitTicks = f.dataReceivedTicks + kClockHz / 2000;    // 0.5 ms in Motive
}

void Simulator::run(const std::atomic<bool>& stop) {
    const net::Fd& command = command_;
    const net::Fd& data = data_;
    std::vector<sockaddr_in> clients;
    sockaddr_in group{};
    if (info_.multicast) {
        group = net::resolve(options_.multicastGroup, options_.dataPort).address;
        const in_addr loopback{htonl(INADDR_LOOPBACK)};
        if (options_.host == "127.0.0.1") setsockopt(data.get(), IPPROTO_IP, IP_MULTICAST_IF, &loopback, sizeof loopback);
    }
    std::vector<std::uint8_t> in(kMaxMessageBytes), out;
    Frame frame;
    const std::uint64_t start = net::monotonicNs();
    const double periodNs = 1e9 / rate_;
    std::uint64_t next = 0;
    const auto numFrames = static_cast<std::uint64_t>(trial_.getNumFrames());
    while (!stop.load()) {
        const auto due = static_cast<std::uint64_t>(static_cast<double>(net::monotonicNs() - start) / periodNs);
        const std::uint64_t nextAt = start + static_cast<std::uint64_t>(static_cast<double>(due + 1) * periodNs);
        const std::uint64_t now = net::monotonicNs();
        if (net::waitReadable(command.get(), nextAt > now ? static_cast<std::int64_t>(nextAt - now) : 0) > 0) {
            sockaddr_in from{};
            socklen_t len = sizeof from;
            const ssize_t n = ::recvfrom(command.get(), in.data(), in.size(), 0, reinterpret_cast<sockaddr*>(&from), &len);
            if (n >= static_cast<ssize_t>(kHeaderBytes)) {
                const std::uint16_t id = static_cast<std::uint16_t>(in[0] | in[1] << 8);
                out.clear();
                if (id == kConnect || id == kKeepAlive) {
                    bool known = false;
                    for (const auto& c : clients) known = known || (c.sin_addr.s_addr == from.sin_addr.s_addr && c.sin_port == from.sin_port);
                    if (!known && clients.size() < 64) clients.push_back(from);
                    if (id == kConnect) appendServerInfo(out, info_);
                } else if (id == kRequestModelDef) {
                    appendModelDefs(out, defs_, version_);
                } else if (id == kDisconnect) {
                    for (std::size_t c = 0; c < clients.size(); ++c)
                        if (clients[c].sin_addr.s_addr == from.sin_addr.s_addr && clients[c].sin_port == from.sin_port) clients.erase(clients.begin() + static_cast<std::ptrdiff_t>(c));
                } else if (id == kRequest) {
                    static const char ok[] = "OK";
                    appendMessage(out, kResponse, ok, sizeof ok);
                } else {
                    appendMessage(out, kUnrecognizedRequest, nullptr, 0);
                }
                if (!out.empty()) ::sendto(command.get(), out.data(), out.size(), 0, reinterpret_cast<sockaddr*>(&from), sizeof from);
            }
        }
        const auto nowDue = static_cast<std::uint64_t>(static_cast<double>(net::monotonicNs() - start) / periodNs);
        while (next <= nowDue) {
            if (!options_.loop && next >= numFrames) break;
            makeFrame(next++, frame);
            out.clear();
            appendFrame(out, frame, version_);
            if (info_.multicast) ::sendto(data.get(), out.data(), out.size(), 0, reinterpret_cast<sockaddr*>(&group), sizeof group);
            for (const auto& c : clients) ::sendto(data.get(), out.data(), out.size(), 0, reinterpret_cast<const sockaddr*>(&c), sizeof c);
            ++served_;
        }
    }
}

}  // namespace rtmsk::natnet
