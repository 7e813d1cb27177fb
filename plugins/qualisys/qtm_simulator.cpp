#include "plugins/qualisys/qtm_simulator.hpp"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cctype>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "plugins/net/socket.hpp"

namespace rtmsk::qtm {

namespace {
constexpr std::size_t kMaxClients = 10;  // as QTM
constexpr const char* kServedVersion = "1.25";

std::string lower(std::string s) {
    for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    return s;
}
}  // namespace

struct Simulator::Client {
    net::Fd fd;
    PacketReader reader{1 << 16};
    bool streaming = false, residuals = false, want3d = false, force = false, forceSingle = false;  // force: the Force component
    std::uint32_t divisor = 1;
    sockaddr_in udpTo{};
    bool udp = false;
    std::uint64_t nextFrame = 0;
};

Simulator::Simulator(const C3dTrial& trial, const SimulatorOptions& options) : trial_(trial), options_(options) {
    if (trial.getNumFrames() == 0) throw std::runtime_error(trial.sourceFile + ": no frames to serve");
    rate_ = options.rate > 0 ? options.rate : trial.pointRate;
    toMillimetres_ = trial.getPointUnitsToMetres() * 1e3;
    residuals_.assign(trial.markerNames.size(), 0.5f);  // mm, what a well-calibrated system reports
    samplesPerFrame_ = trial.plates.empty() ? 0 : static_cast<std::uint32_t>(std::max(trial.analogPerFrame, 1));
    params_.frequency = rate_;
    params_.axisUpwards = "+Z";
    params_.labels = trial.markerNames;
    params_.hasGeneral = params_.has3d = params_.hasForce = true;
    for (std::size_t p = 0; p < trial.plates.size(); ++p) {
        Plate plate;
        plate.id = static_cast<int>(p + 1);
        plate.name = "Force-plate " + std::to_string(p + 1);
        // The plate as the C3D describes it: its corners (FORCE_PLATFORM:CORNERS),
        // transducer origin, channels and calibration, at the analog rate.
        const C3dForcePlate& c = trial.plates[p];
        const double m = trial.getPointUnitsToMetres();
        for (std::size_t k = 0; k < 4; ++k) plate.corners[k] = c.corners[k] * m;
        updatePlateFrame(plate);
        plate.frequency = trial.pointRate * std::max(trial.analogPerFrame, 1);
        plate.type = c.type == 3 ? "Kistler" : "AMTI";
        plate.origin = c.origin * m;
        for (std::size_t k = 0; k < (c.type == 3 ? 8u : 6u); ++k) plate.channels.push_back(c.channels[k] + 1);
        if (c.type == 4) plate.calibration = c.calibration;
        params_.plates.push_back(plate);
    }
    net::Fd listen = net::listenTcp(net::resolve(options.host, options.port));
    port_ = net::getLocalPort(listen.get());
    listenFd_ = ::dup(listen.get());
    net::Fd udp = net::openUdp(net::resolve(options.host == "0.0.0.0" ? "0.0.0.0" : options.host, 0));
    udpFd_ = ::dup(udp.get());
}

Simulator::~Simulator() {
    for (Client* c : clients_) delete c;
    if (listenFd_ >= 0) ::close(listenFd_);
    if (udpFd_ >= 0) ::close(udpFd_);
}

void Simulator::calcFrame(std::uint64_t k, std::vector<float>& xyz, std::vector<float>& forces) const {
    const int n = trial_.getNumFrames();
    const int f = static_cast<int>(k % static_cast<std::uint64_t>(n));
    const std::size_t markers = trial_.markerNames.size();
    xyz.resize(3 * markers);
    for (std::size_t m = 0; m < markers; ++m)
        for (int a = 0; a < 3; ++a) {
            const double v = trial_.markers(f, static_cast<Eigen::Index>(3 * m) + a);
            xyz[3 * m + static_cast<std::size_t>(a)] = std::isfinite(v) ? static_cast<float>(v * toMillimetres_) : std::numeric_limits<float>::quiet_NaN();
        }
    forces.assign(trial_.plates.size() * samplesPerFrame_ * 9, 0.0f);
    const double m = trial_.getPointUnitsToMetres();
    for (std::size_t p = 0; p < trial_.plates.size(); ++p) {
        const C3dForcePlate& plate = trial_.plates[p];
        const Eigen::Matrix3d labToPlate = params_.plates[p].plateToLab.transpose();
        for (std::uint32_t s = 0; s < samplesPerFrame_; ++s) {
            // The samples since the last frame, ending at this frame's time: the
            // latest (what ForceSingle sends) is the one taken with the markers.
            const int row = std::max(0, f * trial_.analogPerFrame - static_cast<int>(samplesPerFrame_ - 1 - s));
            const C3dPlateSample w = calcPlateSample(plate, trial_.analog.row(row));
            const Eigen::Vector3d force = labToPlate * w.force, moment = labToPlate * w.momentAtCenter * m;
            // Where the force acts: the centre of pressure, relative to the surface centre, in mm.
            Eigen::Vector3d cop = Eigen::Vector3d::Zero();
            if (std::abs(force.z()) > 1e-9) cop = Eigen::Vector3d(-moment.y() / force.z(), moment.x() / force.z(), 0) * 1e3;
            float* out = &forces[(p * samplesPerFrame_ + s) * 9];
            for (int a = 0; a < 3; ++a) {
                out[a] = static_cast<float>(force[a]);
                out[3 + a] = static_cast<float>(moment[a]);
                out[6 + a] = static_cast<float>(cop[a]);
            }
        }
    }
}

void Simulator::reply(Client& c, PacketType type, const std::string& text) {
    out_.clear();
    appendString(out_, type, text);
    net::sendAll(c.fd.get(), out_.data(), out_.size(), 100'000'000);
}

bool Simulator::send(Client& c, std::uint64_t k) {
    calcFrame(k, xyz_, forces_);
    out_.clear();
    const auto timestampUs = static_cast<std::uint64_t>(std::llround(static_cast<double>(k) * 1e6 / rate_));
    appendDataPacket(out_, timestampUs, static_cast<std::uint32_t>(k + 1), xyz_.data(), static_cast<std::uint32_t>(trial_.markerNames.size()),
                     c.residuals ? residuals_.data() : nullptr, c.force || c.forceSingle ? forces_.data() : nullptr,
                     static_cast<std::uint32_t>(trial_.plates.size()), samplesPerFrame_,
                     // The number of the first of the samples sent (the frame's own is the last of them).
                     static_cast<std::uint32_t>(k * samplesPerFrame_ >= samplesPerFrame_ - 1 ? k * samplesPerFrame_ - (samplesPerFrame_ - 1) : 0),
                     c.forceSingle, c.force && c.forceSingle);
    ++served_;
    if (c.udp)
        return ::sendto(udpFd_, out_.data(), out_.size(), 0, reinterpret_cast<const sockaddr*>(&c.udpTo), sizeof c.udpTo) >= 0 || errno == EAGAIN;
    return net::sendAll(c.fd.get(), out_.data(), out_.size(), 100'000'000);
}

void Simulator::accept() {
    for (;;) {
        sockaddr_in peer{};
        socklen_t len = sizeof peer;
        const int fd = ::accept4(listenFd_, reinterpret_cast<sockaddr*>(&peer), &len, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (fd < 0) return;
        net::setNoDelay(fd);
        auto* c = new Client;
        c->fd = net::Fd(fd);
        c->udpTo = peer;
        if (clients_.size() >= kMaxClients) {
            reply(*c, PacketType::Error, "Connection refused. Max number of clients reached.");
            delete c;
            continue;
        }
        reply(*c, PacketType::Command, kWelcome);
        clients_.push_back(c);
    }
}

bool Simulator::handle(Client& c) {
    for (;;) {
        const auto r = c.reader.read(c.fd.get(), 0);
        if (r == PacketReader::Timeout) return true;
        if (r != PacketReader::Packet) return false;
        if (c.reader.getType() != static_cast<std::uint32_t>(PacketType::Command)) continue;
        std::istringstream words{std::string(c.reader.getText())};
        std::string command;
        words >> command;
        const std::string verb = lower(command);
        std::vector<std::string> args;
        for (std::string a; words >> a;) args.push_back(a);
        if (verb == "version") {
            if (args.empty()) reply(c, PacketType::Command, std::string("Version is ") + kServedVersion);
            else {
                const double v = std::atof(args[0].c_str());
                reply(c, PacketType::Command, v >= 1.0 && v <= 1.25 ? "Version set to " + args[0] : "Version NOT supported");
            }
        } else if (verb == "getstate") {
            // The last event, as an Event packet (a replay: RT from file started).
            const std::uint8_t event = 8;
            out_.clear();
            appendPacket(out_, PacketType::Event, &event, 1);
            if (!net::sendAll(c.fd.get(), out_.data(), out_.size(), 100'000'000)) return false;
        } else if (verb == "qtmversion") {
            reply(c, PacketType::Command, "QTM Version is 2.17 (build 4000)");
        } else if (verb == "byteorder") {
            reply(c, PacketType::Command, "Byte order is little endian");
        } else if (verb == "takecontrol") {
            reply(c, PacketType::Command, "You are now master");
        } else if (verb == "releasecontrol") {
            reply(c, PacketType::Command, "You are now a regular client");
        } else if (verb == "getparameters") {
            Parameters p = params_;
            bool all = args.empty();
            p.hasGeneral = p.has3d = p.hasForce = false;
            for (const auto& a : args) {
                const std::string w = lower(a);
                all = all || w == "all";
                p.hasGeneral = p.hasGeneral || w == "general";
                p.has3d = p.has3d || w == "3d";
                p.hasForce = p.hasForce || w == "force";
            }
            if (all) p.hasGeneral = p.has3d = p.hasForce = true;
            reply(c, PacketType::Xml, makeParametersXml(p, kServedVersion));
        } else if (verb == "getcurrentframe" || verb == "streamframes") {
            if (verb == "streamframes" && !args.empty() && lower(args[0]) == "stop") {
                c.streaming = false;
                continue;
            }
            c.want3d = c.residuals = c.force = c.forceSingle = c.udp = false;
            c.divisor = 1;
            for (const auto& a : args) {
                const std::string w = lower(a);
                if (w == "3d") c.want3d = true;
                else if (w == "3dres") c.want3d = c.residuals = true;
                else if (w == "force") c.force = true;
                else if (w == "forcesingle") c.forceSingle = true;
                else if (w == "all") c.want3d = c.force = true;
                else if (w.rfind("frequencydivisor:", 0) == 0) c.divisor = static_cast<std::uint32_t>(std::max(1, std::atoi(w.c_str() + 17)));
                else if (w.rfind("frequency:", 0) == 0) {
                    const double hz = std::atof(w.c_str() + 10);
                    c.divisor = hz > 0 ? static_cast<std::uint32_t>(std::max(1.0, std::round(rate_ / hz))) : 1;
                } else if (w.rfind("udp:", 0) == 0) {
                    // UDP:port or UDP:address:port
                    const std::string rest = a.substr(4);
                    const auto colon = rest.rfind(':');
                    const std::string port = colon == std::string::npos ? rest : rest.substr(colon + 1);
                    c.udp = true;
                    c.udpTo.sin_port = htons(static_cast<std::uint16_t>(std::atoi(port.c_str())));
                    if (colon != std::string::npos) inet_pton(AF_INET, rest.substr(0, colon).c_str(), &c.udpTo.sin_addr);
                }
            }
            if (verb == "getcurrentframe") {
                const bool udp = c.udp;
                c.udp = false;
                if (!send(c, current_)) return false;
                c.udp = udp;
            } else {
                c.streaming = true;
                c.nextFrame = current_;
            }
        } else {
            reply(c, PacketType::Error, "Parse Error");
        }
    }
}

void Simulator::run(const std::atomic<bool>& stop) {
    const std::uint64_t start = net::monotonicNs();
    const double periodNs = 1e9 / rate_;
    const auto numFrames = static_cast<std::uint64_t>(trial_.getNumFrames());
    while (!stop.load()) {
        const std::uint64_t now = net::monotonicNs();
        current_ = static_cast<std::uint64_t>(static_cast<double>(now - start) / periodNs);
        const auto nextDue = start + static_cast<std::uint64_t>(static_cast<double>(current_ + 1) * periodNs);
        fds_.assign(1, pollfd{listenFd_, POLLIN, 0});
        for (Client* c : clients_) fds_.push_back({c->fd.get(), POLLIN, 0});
        net::pollFds(fds_.data(), fds_.size(), static_cast<std::int64_t>(std::min<std::uint64_t>(nextDue > now ? nextDue - now : 0, 50'000'000)));
        if (fds_[0].revents) accept();
        for (std::size_t k = 0; k < clients_.size();) {
            Client& c = *clients_[k];
            bool keep = handle(c);
            if (keep && c.streaming) {
                const std::uint64_t due = static_cast<std::uint64_t>(static_cast<double>(net::monotonicNs() - start) / periodNs);
                if (!options_.loop && due >= numFrames) {
                    out_.clear();
                    appendPacket(out_, PacketType::NoMoreData, nullptr, 0);
                    keep = net::sendAll(c.fd.get(), out_.data(), out_.size(), 100'000'000);
                    c.streaming = false;
                } else {
                    // Every frame due since the last one sent: a late loop catches up, nothing is skipped.
                    while (keep && c.nextFrame <= due) {
                        if (c.nextFrame % c.divisor == 0) keep = send(c, c.nextFrame);
                        ++c.nextFrame;
                    }
                }
            }
            if (keep) {
                ++k;
            } else {
                delete clients_[k];
                clients_.erase(clients_.begin() + static_cast<std::ptrdiff_t>(k));
            }
        }
    }
}

}  // namespace rtmsk::qtm
