// natnet driver: labelled markers from OptiTrack Motive over NatNet 3.x/4.x
// (natnet_protocol.hpp), live or from a packet capture.
//
// Live: Connect on the command port (1510) answers with the server info (the
// NatNet version, the data port, multicast or not); RequestModelDef gives the
// names. Frames arrive on the data port, multicast (joined) or unicast (the
// server sends to the socket our keep-alives come from, renewed every second).
// Without frames for 2 s the driver reports "waiting for Motive at
// host:port" and asks again every second; no wait outlasts read()'s timeout.
//
// Replay: `pcap=<file>` reads a capture (pcapng or pcap) of a Motive session,
// takes the server info and model definitions from its command traffic, and
// delivers its frames at their recorded times (speed 1; 0 = at once).
//
// Markers: every marker of every rigid body and skeleton in the model
// definitions, named by its marker set (Motive's marker name; "Model_marker"
// when two models use the same name), through markers_file when given. A
// marker that is occluded, or absent from a frame, is NaN (occluded=keep
// passes Motive's last position instead). Frame-number gaps are lost frames;
// the frame's time stamp (s) is the device time. Metres, as Motive sends
// them, then `axes`.
//
// Force plates: every plate of the model definitions, in their order. Its
// calibrated channels Fx, Fy, Fz, Mx, My, Mz (found by name) are read as a
// C3D type-2 plate's, which is how Motive's own C3D export writes them:
// force and moment about the transducer in the plate's frame, whose axes
// follow from the corners (world coordinates, metres) and whose `origin`
// leads from the transducer to the surface centre. Each frame's newest
// sample is the one taken with the markers; a frame without a sample keeps
// the last load. Only our simulator has checked that reading (as for QTM):
// doc/drivers.md says how a lab confirms it on its own Motive.
//
// Options: server (127.0.0.1), command_port (1510), connection (multicast |
// unicast), multicast_group (239.255.42.99), local_address (the interface to
// join on), version (auto | 3.0 | 3.1 | 4.0 | 4.1), pcap, speed, loop,
// max_frames, axes, markers_file, occluded (nan | keep), connect_timeout_s (10),
// min_load_n (20: below it along the plate's normal, the point is the centre).
#include <arpa/inet.h>
#include <sys/socket.h>
#include <time.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "plugins/natnet/natnet_protocol.hpp"
#include "plugins/natnet/pcap_file.hpp"
#include "plugins/net/socket.hpp"
#include "rtmsk/driver_lab.hpp"
#include "rtmsk/driver_names.hpp"
#include "rtmsk/driver_pacing.hpp"
#include "rtmsk/driver_sdk.hpp"
#include "rtmsk/frame_gaps.hpp"

namespace {

using namespace rtmsk;
using plugins::parseIntegerOption;
using plugins::parseNumberOption;

constexpr std::uint64_t kSilenceNs = 2'000'000'000, kResendNs = 1'000'000'000;

std::uint16_t messageId(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | p[1] << 8); }
std::uint16_t messageSize(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[2] | p[3] << 8); }

class NatNetDriver final : public plugins::DriverBase {
public:
    void configure(const std::string& key, const std::string& value) override {
        if (key == "server") server_ = value;
        else if (key == "command_port") commandPort_ = static_cast<std::uint16_t>(parseIntegerOption(key, value, 1, 65535));
        else if (key == "connection") {
            if (value != "multicast" && value != "unicast") throw std::invalid_argument("connection='" + value + "': expected multicast or unicast");
            multicast_ = value == "multicast";
        } else if (key == "multicast_group") group_ = value;
        else if (key == "local_address") localAddress_ = value;
        else if (key == "version") {
            if (value != "auto") forcedVersion_ = natnet::parseVersion(value), hasForcedVersion_ = true;
        } else if (key == "pcap") pcap_ = value;
        else if (key == "speed") speed_ = parseNumberOption(key, value, 0, 1e6);
        else if (key == "loop") loop_ = plugins::parseFlagOption(key, value);
        else if (key == "max_frames") maxFrames_ = parseIntegerOption(key, value, 0, 1LL << 50);
        else if (key == "axes") labToModel_ = plugins::parseAxes(value);
        else if (key == "markers_file") nameMap_ = plugins::readMarkerNameMap(value);
        else if (key == "occluded") {
            if (value != "nan" && value != "keep") throw std::invalid_argument("occluded='" + value + "': expected nan or keep");
            keepOccluded_ = value == "keep";
        } else if (key == "connect_timeout_s") connectTimeoutNs_ = static_cast<std::int64_t>(parseNumberOption(key, value, 0.01, 3600) * 1e9);
        else if (key == "min_load_n") minLoad_ = parseNumberOption(key, value, 0, 1e5);
        else
            throw std::invalid_argument("unknown option '" + key +
                                        "' (known: server, command_port, connection, multicast_group, local_address, version, pcap, "
                                        "speed, loop, max_frames, axes, markers_file, occluded, connect_timeout_s, min_load_n)");
    }

    void start(rtmsk_driver_info& info) override {
        if (!pcap_.empty()) startReplay();
        else startLive();
        bindMarkers();
        bindPlates();
        info.num_markers = static_cast<std::uint32_t>(names_.size());
        info.marker_names = namePointers_.data();
        info.num_plates = static_cast<std::uint32_t>(plates_.size());
        info.nominal_rate_hz = rate_;
        delivered_ = lost_ = 0;
        gaps_.reset();
        frame_.reserve(ids_.size() + 256, 64);
    }

    int read(rtmsk_driver_sample& s, std::int64_t timeoutNs) override {
        if (maxFrames_ > 0 && delivered_ >= maxFrames_) return RTMSK_READ_END;
        return pcap_.empty() ? readLive(s, timeoutNs) : readReplay(s, timeoutNs);
    }

    void stop() override {
        if (command_.isOpen()) {
            out_.clear();
            natnet::appendMessage(out_, natnet::kDisconnect, nullptr, 0);
            sendCommand();
        }
        command_.reset();
        data_.reset();
    }

    const char* getStatus() override { return status_.c_str(); }

private:
    // ---- replay ----
    void startReplay() {
        const auto datagrams = natnet::readUdpDatagrams(pcap_);
        messages_.clear();
        bool haveInfo = false, haveDefs = false;
        version_ = hasForcedVersion_ ? forcedVersion_ : natnet::Version{3, 0};
        for (const auto& d : datagrams) {
            if (d.payload.size() < natnet::kHeaderBytes) continue;
            const std::uint16_t id = messageId(d.payload.data());
            const std::size_t size = std::min<std::size_t>(messageSize(d.payload.data()), d.payload.size() - natnet::kHeaderBytes);
            if (id == natnet::kServerInfo && !haveInfo) {
                natnet::ServerInfo si;
                if (!natnet::decodeServerInfo(d.payload.data() + natnet::kHeaderBytes, size, si)) {
                    haveInfo = true;
                    if (!hasForcedVersion_) version_ = si.getVersion();
                }
            } else if (id == natnet::kModelDef && !haveDefs) {
                if (const char* why = natnet::decodeModelDefs(d.payload.data() + natnet::kHeaderBytes, size, version_, defs_))
                    throw std::runtime_error(pcap_ + ": the model definitions cannot be read: " + why);
                haveDefs = true;
            } else if (id == natnet::kFrameOfData) {
                messages_.push_back({d.time, d.payload});
            }
        }
        if (!haveDefs) throw std::runtime_error(pcap_ + ": the capture holds no model definitions (start it before the client connects)");
        if (messages_.empty()) throw std::runtime_error(pcap_ + ": the capture holds no NatNet frames");
        next_ = 0;
        pacer_.setSpeed(speed_);
        pacer_.restart();
        // The nominal rate from the frames' own time stamps.
        natnet::Frame a, b;
        rate_ = 0;
        if (messages_.size() > 1 && !decode(messages_.front().second, a) && !decode(messages_.back().second, b) && b.frameNumber > a.frameNumber)
            rate_ = (b.frameNumber - a.frameNumber) / (b.timestamp - a.timestamp);
        lapSeconds_ = messages_.back().first - messages_.front().first + (rate_ > 0 ? 1 / rate_ : 0);
        setStatus("replaying " + pcap_ + " (NatNet " + std::to_string(version_.major) + "." + std::to_string(version_.minor) + ", " +
                  std::to_string(messages_.size()) + " frames)");
    }

    int readReplay(rtmsk_driver_sample& s, std::int64_t timeoutNs) {
        if (next_ >= messages_.size()) {
            if (!loop_) return RTMSK_READ_END;
            next_ = 0;
            ++laps_;
        }
        const auto& m = messages_[next_];
        if (!pacer_.waitFor(m.first + laps_ * lapSeconds_, timeoutNs)) return RTMSK_READ_TIMEOUT;
        ++next_;
        if (const char* why = decode(m.second, frame_)) {
            ++lost_;
            setStatus(pcap_ + ": a frame was refused: " + why);
            return RTMSK_READ_TIMEOUT;
        }
        fill(s, net::monotonicNs());
        return RTMSK_READ_SAMPLE;
    }

    const char* decode(const std::vector<std::uint8_t>& message, natnet::Frame& into) const {
        const std::size_t size = messageSize(message.data());
        if (size > message.size() - natnet::kHeaderBytes) return "the message is shorter than its header says";
        return natnet::decodeFrame(message.data() + natnet::kHeaderBytes, size, version_, into);
    }

    // ---- live ----
    void startLive() {
        serverEndpoint_ = net::resolve(server_, commandPort_);
        command_ = net::openUdp(net::resolve("0.0.0.0", 0));
        buffer_.resize(natnet::kMaxMessageBytes);
        const std::uint64_t deadline = net::monotonicNs() + static_cast<std::uint64_t>(connectTimeoutNs_);
        natnet::ServerInfo si;
        bool haveInfo = false, haveDefs = false;
        std::uint64_t lastAsk = 0;
        while (!(haveInfo && haveDefs)) {
            const std::uint64_t now = net::monotonicNs();
            if (now >= deadline)
                throw std::runtime_error("no Motive (NatNet server) at " + serverEndpoint_.text + (haveInfo ? ": it sent no model definitions" : ": no answer to Connect") +
                                         " (is streaming enabled in Motive, and is this the address it streams on?)");
            if (now - lastAsk > 300'000'000) {
                out_.clear();
                if (!haveInfo) natnet::appendConnect(out_, hasForcedVersion_ ? forcedVersion_ : natnet::Version{4, 1});
                else natnet::appendMessage(out_, natnet::kRequestModelDef, nullptr, 0);
                sendCommand();
                lastAsk = now;
            }
            if (net::waitReadable(command_.get(), 50'000'000) <= 0) continue;
            const ssize_t n = ::recv(command_.get(), buffer_.data(), buffer_.size(), 0);
            if (n < static_cast<ssize_t>(natnet::kHeaderBytes)) continue;
            const std::uint16_t id = messageId(buffer_.data());
            const std::size_t size = std::min<std::size_t>(messageSize(buffer_.data()), static_cast<std::size_t>(n) - natnet::kHeaderBytes);
            if (id == natnet::kServerInfo && !natnet::decodeServerInfo(buffer_.data() + natnet::kHeaderBytes, size, si)) {
                haveInfo = true;
                version_ = hasForcedVersion_ ? forcedVersion_ : si.getVersion();
                lastAsk = 0;
            } else if (id == natnet::kModelDef && haveInfo) {
                if (const char* why = natnet::decodeModelDefs(buffer_.data() + natnet::kHeaderBytes, size, version_, defs_))
                    throw std::runtime_error("Motive at " + serverEndpoint_.text + " sent model definitions that cannot be read: " + why);
                haveDefs = true;
            }
        }
        const bool multicast = multicast_ && si.multicast;
        if (multicast) {
            char group[INET_ADDRSTRLEN];
            inet_ntop(AF_INET, si.multicastGroup, group, sizeof group);
            data_ = net::openUdp(net::resolve("0.0.0.0", si.dataPort), group_.empty() ? std::string(group) : group_, localAddress_);
        } else {
            data_ = net::openUdp(net::resolve("0.0.0.0", 0));
            sendKeepAlive();
        }
        unicast_ = !multicast;
        rate_ = 0;  // learned from the frames
        lastFrameNs_ = lastAskNs_ = net::monotonicNs();
        setStatus("streaming from Motive at " + serverEndpoint_.text + " (NatNet " + std::to_string(version_.major) + "." +
                  std::to_string(version_.minor) + (multicast ? ", multicast" : ", unicast") + ")");
    }

    int readLive(rtmsk_driver_sample& s, std::int64_t timeoutNs) {
        const std::uint64_t deadline = net::monotonicNs() + static_cast<std::uint64_t>(timeoutNs > 0 ? timeoutNs : 0);
        for (;;) {
            const std::uint64_t now = net::monotonicNs();
            if (now - lastAskNs_ > kResendNs) {
                lastAskNs_ = now;
                if (now - lastFrameNs_ > kSilenceNs) {
                    setStatus("waiting for Motive at " + serverEndpoint_.text + ": no frames for " +
                              std::to_string((now - lastFrameNs_) / 1000000000) + " s");
                    out_.clear();
                    natnet::appendConnect(out_, version_);
                    sendCommand();
                }
                if (unicast_) sendKeepAlive();
            }
            drainCommands();
            const std::int64_t left = now >= deadline ? 0 : static_cast<std::int64_t>(deadline - now);
            if (net::waitReadable(data_.get(), std::min<std::int64_t>(left, 100'000'000)) <= 0) {
                if (net::monotonicNs() >= deadline) return RTMSK_READ_TIMEOUT;
                continue;
            }
            const net::Datagram d = net::receiveFrom(data_.get(), buffer_.data(), buffer_.size(), 0);
            const ssize_t n = d.bytes;
            const std::uint64_t arrival = net::monotonicNs();
            // Frames only from the server the command channel talks to: any
            // other host's datagrams (a spoofer on the network) are dropped,
            // counted, and said once.
            if (n > 0 && d.from.s_addr != serverEndpoint_.address.sin_addr.s_addr) {
                if (foreign_++ == 0)
                    setStatus("streaming from Motive at " + serverEndpoint_.text + "; ignoring datagrams from " + net::formatAddress(d.from) +
                              ", which is not the server");
                continue;
            }
            if (n < static_cast<ssize_t>(natnet::kHeaderBytes) || messageId(buffer_.data()) != natnet::kFrameOfData) continue;
            const std::size_t size = messageSize(buffer_.data());
            const char* why = size > static_cast<std::size_t>(n) - natnet::kHeaderBytes ? "the datagram is shorter than its header says"
                                                                                           : natnet::decodeFrame(buffer_.data() + natnet::kHeaderBytes, size, version_, frame_);
            if (why) {
                ++lost_;
                setStatus("Motive at " + serverEndpoint_.text + ": a frame was refused: " + why);
                continue;
            }
            if (now - lastFrameNs_ > kSilenceNs)
                setStatus("streaming from Motive at " + serverEndpoint_.text + " again");
            lastFrameNs_ = arrival;
            fill(s, arrival);
            return RTMSK_READ_SAMPLE;
        }
    }

    void drainCommands() {
        while (net::waitReadable(command_.get(), 0) > 0) {
            const ssize_t n = ::recv(command_.get(), buffer_.data(), buffer_.size(), 0);
            if (n <= 0) return;  // server info after a reconnection, responses: nothing to act on
        }
    }

    void sendCommand() {
        ::sendto(command_.get(), out_.data(), out_.size(), 0, reinterpret_cast<const sockaddr*>(&serverEndpoint_.address), sizeof serverEndpoint_.address);
    }
    void sendKeepAlive() {
        out_.clear();
        natnet::appendMessage(out_, natnet::kKeepAlive, nullptr, 0);
        ::sendto(data_.get(), out_.data(), out_.size(), 0, reinterpret_cast<const sockaddr*>(&serverEndpoint_.address), sizeof serverEndpoint_.address);
    }

    // ---- both ----
    void bindMarkers() {
        std::vector<std::pair<std::uint32_t, std::pair<std::string, std::string>>> found;  // id, (model, marker)
        std::map<std::string, int> uses;
        auto addModel = [&](std::int32_t id, const std::string& name) {
            for (const auto& set : defs_.markerSets)
                if (set.name == name)
                    for (std::size_t k = 0; k < set.markers.size(); ++k) {
                        found.push_back({static_cast<std::uint32_t>(id) << 16 | static_cast<std::uint32_t>(k + 1), {name, set.markers[k]}});
                        ++uses[set.markers[k]];
                    }
        };
        for (const auto& b : defs_.rigidBodies) addModel(b.id, b.name);
        for (const auto& s : defs_.skeletons) addModel(s.second, s.first);
        if (found.empty()) throw std::runtime_error("the model definitions name no rigid body or skeleton markers to track");
        std::vector<std::string> names;
        ids_.clear();
        for (const auto& [id, mm] : found) {
            ids_.push_back(id);
            names.push_back(uses[mm.second] > 1 ? mm.first + "_" + mm.second : mm.second);
        }
        names_ = plugins::applyMarkerNameMap(names, nameMap_);
        namePointers_.clear();
        for (const auto& n : names_) namePointers_.push_back(n.c_str());
        order_.resize(ids_.size());
        for (std::size_t k = 0; k < ids_.size(); ++k) order_[k] = {ids_[k], static_cast<std::uint32_t>(k)};
        std::sort(order_.begin(), order_.end());
        markers_.assign(3 * ids_.size(), std::numeric_limits<double>::quiet_NaN());
    }

    void bindPlates() {
        plates_.clear();
        for (const natnet::ForcePlateDef& d : defs_.forcePlates) {
            const std::string which = "force plate " + std::to_string(d.id) + (d.serial.empty() ? "" : " (" + d.serial + ")");
            if (d.channelDataType != 0)
                throw std::runtime_error(which + " streams raw analog voltages (channel data type " + std::to_string(d.channelDataType) +
                                         "): set Motive to stream calibrated force plate data");
            BoundPlate b;
            b.id = d.id;
            static const char* const kChannels[6] = {"fx", "fy", "fz", "mx", "my", "mz"};
            std::string listed;
            for (const auto& name : d.channels) listed += (listed.empty() ? "" : ", ") + name;
            for (int k = 0; k < 6; ++k) {
                for (std::size_t c = 0; c < d.channels.size(); ++c) {
                    std::string lower = d.channels[c];
                    for (char& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
                    if (lower == kChannels[k]) b.channel[k] = static_cast<int>(c);
                }
                if (b.channel[k] < 0)
                    throw std::runtime_error(which + ": its channels are [" + listed + "]; Fx, Fy, Fz, Mx, My and Mz are needed");
            }
            std::array<Eigen::Vector3d, 4> corners;
            for (int k = 0; k < 4; ++k)
                corners[static_cast<std::size_t>(k)] = Eigen::Vector3d(d.corners[3 * k], d.corners[3 * k + 1], d.corners[3 * k + 2]);
            if (!plugins::calcPlateFrame(corners, b.plateToLab, b.center)) throw std::runtime_error(which + ": its corners are degenerate");
            b.origin = Eigen::Vector3d(d.origin[0], d.origin[1], d.origin[2]);
            plates_.push_back(b);
        }
        loads_.assign(9 * plates_.size(), 0.0);
        plateSamples_.assign(9 * plates_.size() * RTMSK_MAX_PLATE_SAMPLES, 0.0);
        for (std::size_t k = 0; k < plates_.size(); ++k) setPlateUnloaded(k);
    }
    void setPlateUnloaded(std::size_t k) {
        const plugins::PlateMeasurement m{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), plates_[k].center, plates_[k].plateToLab.col(2)};
        plugins::calcPlateLoad(m, labToModel_, minLoad_, &loads_[9 * k]);
    }
    void fillPlates() {
        for (const natnet::AnalogData& a : frame_.forcePlates) {
            std::size_t k = 0;
            while (k < plates_.size() && plates_[k].id != a.id) ++k;
            if (k == plates_.size()) continue;  // a plate the definitions do not name
            const BoundPlate& plate = plates_[k];
            double value[6];
            bool sampled = true, finite = true;
            for (int c = 0; c < 6; ++c) {
                if (static_cast<std::uint32_t>(plate.channel[c]) >= a.channels.count) {
                    sampled = false;
                    break;
                }
                const natnet::Span& ch = frame_.channels[a.channels.first + static_cast<std::uint32_t>(plate.channel[c])];
                if (ch.count == 0) {
                    sampled = false;
                    break;
                }
                value[c] = frame_.samples[ch.first + ch.count - 1];  // the newest: taken with the markers
                finite = finite && std::isfinite(value[c]);
            }
            if (!sampled) continue;  // no new sample: the last load holds
            if (!finite) {
                setPlateUnloaded(k);
                continue;
            }
            measurePlate(k, value, &loads_[9 * k]);
        }
    }
    // [rt] One sample of plate k's Fx..Mz (about its transducer, its frame) as the ABI's load.
    void measurePlate(std::size_t k, const double value[6], double* out) const {
        const auto& plate = plates_[k];
        const Eigen::Vector3d force(value[0], value[1], value[2]), moment(value[3], value[4], value[5]);
        const plugins::PlateMeasurement m{plate.plateToLab * force, plate.plateToLab * (moment + force.cross(plate.origin)), plate.center,
                                          plate.plateToLab.col(2)};
        plugins::calcPlateLoad(m, labToModel_, minLoad_, out);
    }

    // [rt] Every plate's every sample of this frame (ABI 1.4), when each
    // plate's six channels carry the same number of them and their interval
    // is known: the frames' rate over that count (the stream's rate, or the
    // time since the previous frame over the frames between). Returns the
    // count; 0: none delivered (plates[] alone).
    std::uint32_t fillPlateSamples() {
        std::uint32_t count = 0;
        for (std::size_t k = 0; k < plates_.size(); ++k) {
            const natnet::AnalogData* a = findPlateData(plates_[k].id);
            if (!a) return 0;
            for (int c = 0; c < 6; ++c) {
                if (static_cast<std::uint32_t>(plates_[k].channel[c]) >= a->channels.count) return 0;
                const std::uint32_t n = frame_.channels[a->channels.first + static_cast<std::uint32_t>(plates_[k].channel[c])].count;
                if (n == 0 || n > RTMSK_MAX_PLATE_SAMPLES || (count && n != count)) return 0;
                count = n;
            }
        }
        double framePeriod = rate_ > 0 ? 1 / rate_ : 0;
        const int frames = frame_.frameNumber - previousFrameNumber_;
        if (framePeriod <= 0 && previousTimestamp_ > 0 && frames > 0) framePeriod = (frame_.timestamp - previousTimestamp_) / frames;
        if (!(framePeriod > 0) || count == 0) return 0;
        plateIntervalS_ = framePeriod / count;
        for (std::size_t k = 0; k < plates_.size(); ++k) {
            const natnet::AnalogData& a = *findPlateData(plates_[k].id);
            const BoundPlate& plate = plates_[k];
            for (std::uint32_t j = 0; j < count; ++j) {
                double value[6];
                bool finite = true;
                for (int c = 0; c < 6; ++c) {
                    value[c] = frame_.samples[frame_.channels[a.channels.first + static_cast<std::uint32_t>(plate.channel[c])].first + j];
                    finite = finite && std::isfinite(value[c]);
                }
                double* out = &plateSamples_[9 * (j * plates_.size() + k)];
                if (finite) measurePlate(k, value, out);
                else std::fill(out, out + 9, std::numeric_limits<double>::quiet_NaN());
            }
        }
        return count;
    }
    const natnet::AnalogData* findPlateData(std::int32_t id) const {
        for (const natnet::AnalogData& a : frame_.forcePlates)
            if (a.id == id) return &a;
        return nullptr;
    }

    void fill(rtmsk_driver_sample& s, std::uint64_t arrival) {
        gaps_.update(frame_.frameNumber);
        std::fill(markers_.begin(), markers_.end(), std::numeric_limits<double>::quiet_NaN());
        for (const natnet::LabeledMarker& m : frame_.labeled) {
            if (m.isOccluded() && !keepOccluded_) continue;
            const auto it = std::lower_bound(order_.begin(), order_.end(), std::pair<std::uint32_t, std::uint32_t>{m.id, 0});
            if (it == order_.end() || it->first != m.id) continue;  // unlabelled, or a model not defined
            const Eigen::Vector3d model = labToModel_ * Eigen::Vector3d(m.x, m.y, m.z);
            for (int a = 0; a < 3; ++a) markers_[3 * it->second + static_cast<std::uint32_t>(a)] = model[a];
        }
        s.frame_number = static_cast<std::uint64_t>(frame_.frameNumber);
        s.device_time_s = frame_.timestamp;
        s.markers = markers_.data();
        fillPlates();
        s.plates = loads_.empty() ? nullptr : loads_.data();
        if (const std::uint32_t count = fillPlateSamples(); count > 0 && RTMSK_SAMPLE_HAS(s, plate_samples)) {
            s.plate_sample_count = count;
            s.plate_sample_interval_s = plateIntervalS_;
            s.plate_samples = plateSamples_.data();
        }
        previousTimestamp_ = frame_.timestamp, previousFrameNumber_ = frame_.frameNumber;
        if (RTMSK_SAMPLE_HAS(s, lost_frames)) {
            s.arrival_ns = arrival;
            s.lost_frames = lost_ + gaps_.getLost();
        }
        ++delivered_;
    }

    void setStatus(const std::string& text) { status_ = text; }

    std::string server_ = "127.0.0.1", group_, localAddress_, pcap_;
    std::uint16_t commandPort_ = natnet::kCommandPort;
    bool multicast_ = true, unicast_ = false, loop_ = false, keepOccluded_ = false, hasForcedVersion_ = false;
    natnet::Version forcedVersion_, version_;
    double speed_ = 1.0, rate_ = 0, lapSeconds_ = 0;
    long long maxFrames_ = 0, delivered_ = 0;
    std::int64_t connectTimeoutNs_ = 10'000'000'000;
    Eigen::Matrix3d labToModel_ = Eigen::Matrix3d::Identity();
    std::map<std::string, std::string> nameMap_;

    net::Endpoint serverEndpoint_;
    net::Fd command_, data_;
    natnet::ModelDefs defs_;
    natnet::Frame frame_;
    std::vector<std::pair<double, std::vector<std::uint8_t>>> messages_;
    std::size_t next_ = 0;
    int laps_ = 0;
    plugins::Pacer pacer_;
    std::vector<std::uint8_t> buffer_, out_;
    std::vector<std::uint32_t> ids_;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> order_;  // (labelled id, marker index), sorted for lookup
    std::vector<std::string> names_;
    std::vector<const char*> namePointers_;
    std::vector<double> markers_;
    struct BoundPlate {
        std::int32_t id = 0;
        int channel[6] = {-1, -1, -1, -1, -1, -1};  // Fx, Fy, Fz, Mx, My, Mz among the plate's channels
        Eigen::Matrix3d plateToLab = Eigen::Matrix3d::Identity();
        Eigen::Vector3d center = Eigen::Vector3d::Zero(), origin = Eigen::Vector3d::Zero();
    };
    std::vector<BoundPlate> plates_;
    std::vector<double> loads_;  // 9 per plate, the ABI's
    std::vector<double> plateSamples_;  // ABI 1.4: up to RTMSK_MAX_PLATE_SAMPLES x plates x 9 a frame
    double plateIntervalS_ = 0, previousTimestamp_ = 0;
    std::int32_t previousFrameNumber_ = 0;
    double minLoad_ = 20;
    std::uint64_t lost_ = 0, lastFrameNs_ = 0, lastAskNs_ = 0;
    std::uint64_t foreign_ = 0;  // datagrams from another host than the server, dropped
    rtmsk::plugins::FrameGapCounter gaps_;  // the server's frame numbers: gaps, and restarts of its counter
    std::string status_;
};

}  // namespace

RTMSK_EXPORT_DRIVER(NatNetDriver, "natnet", "1.0")
