// qualisys driver: live 3D markers and force plates from Qualisys Track
// Manager over its real-time protocol (qtm_protocol.hpp).
//
// Set-up, on start() and again after every reconnection: connect (TCP,
// little-endian port), "Version 1.20", "GetParameters General 3D Force",
// then "StreamFrames AllFrames|FrequencyDivisor:n [UDP:port] 3D|3DRes
// [Force|ForceSingle]". Labels are the marker names (through markers_file
// when given); a label QTM does not track this frame is NaN. Gaps in QTM's
// frame numbers are lost camera frames, and its time stamp (microseconds)
// is the device time. A frame refused as broken is lost the same way: it
// leaves a gap.
//
// Force plates: QTM sends force, moment and application point in the plate's
// own frame, whose axes follow from the corners in the parameters (as in
// C3D: z into the floor) and whose origin is the centre of the plate's
// surface; the moment is taken about that centre. They are taken in the
// convention QTM's C3D export has (the reaction on the subject, as OpenSim
// reads the C3D), turned into lab axes, then model axes (`axes`). Only our
// simulator has checked that convention: the README says how a lab confirms
// it on its own QTM.
//
// When QTM goes away, read() reports "waiting for QTM at host:port" through
// the status line and tries again every 0.5 s; no attempt waits longer than
// the read's own timeout, so a stop is never held up.
//
// Options: host (127.0.0.1), port (22223), protocol (1.20), frequency_divisor
// (1 = every frame), udp_port (0 = stream over the TCP connection), residuals
// (false), force (ForceSingle | Force | none), axes (x,y,z), markers_file,
// min_load_n (20), connect_timeout_s (10, for start()), max_frames (0 = no limit).
#include <sys/socket.h>
#include <time.h>

#include <Eigen/Core>
#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "plugins/net/socket.hpp"
#include "plugins/qualisys/qtm_protocol.hpp"
#include "rtmsk/driver_lab.hpp"
#include "rtmsk/driver_names.hpp"
#include "rtmsk/driver_sdk.hpp"
#include "rtmsk/frame_gaps.hpp"

namespace {

using namespace rtmsk;
using plugins::parseIntegerOption;
using plugins::parseNumberOption;

constexpr std::int64_t kRetryNs = 500'000'000;
constexpr std::uint64_t kSilenceNs = 2'000'000'000;  // no frame this long after streaming: said in the status
constexpr std::int64_t kHandshakeNs = 2'000'000'000;
constexpr double kQtmLengthToMetres = 1e-3;  // 3D data is always mm

class QtmDriver final : public plugins::DriverBase {
public:
    void configure(const std::string& key, const std::string& value) override {
        if (key == "host") host_ = value;
        else if (key == "port") port_ = static_cast<std::uint16_t>(parseIntegerOption(key, value, 1, 65535));
        else if (key == "protocol") {
            parseNumberOption(key, value, 1.20, 9.99);  // refuses what is not a version we speak
            protocol_ = value;
        } else if (key == "frequency_divisor") divisor_ = static_cast<std::uint32_t>(parseIntegerOption(key, value, 1, 1000));
        else if (key == "udp_port") udpPort_ = static_cast<std::uint16_t>(parseIntegerOption(key, value, 0, 65535));
        else if (key == "residuals") residuals_ = plugins::parseFlagOption(key, value);
        else if (key == "force") {
            if (value != "ForceSingle" && value != "Force" && value != "none")
                throw std::invalid_argument("force='" + value + "': expected ForceSingle, Force or none");
            force_ = value;
        } else if (key == "axes") labToModel_ = plugins::parseAxes(value);
        else if (key == "markers_file") nameMap_ = plugins::readMarkerNameMap(value);
        else if (key == "min_load_n") minLoad_ = parseNumberOption(key, value, 0, 1e6);
        else if (key == "connect_timeout_s") connectTimeoutNs_ = static_cast<std::int64_t>(parseNumberOption(key, value, 0.01, 3600) * 1e9);
        else if (key == "max_frames") maxFrames_ = parseIntegerOption(key, value, 0, 1LL << 50);
        else
            throw std::invalid_argument("unknown option '" + key +
                                        "' (known: host, port, protocol, frequency_divisor, udp_port, residuals, force, axes, "
                                        "markers_file, min_load_n, connect_timeout_s, max_frames)");
    }

    void start(rtmsk_driver_info& info) override {
        endpoint_ = net::resolve(host_, port_);
        std::string error;
        const std::uint64_t deadline = net::monotonicNs() + static_cast<std::uint64_t>(connectTimeoutNs_);
        while (!setUp(error)) {
            if (net::monotonicNs() >= deadline)
                throw std::runtime_error("no QTM RT server at " + endpoint_.text + ": " + error + " (waited " +
                                         std::to_string(connectTimeoutNs_ / 1000000000.0).substr(0, 4) +
                                         " s; is QTM running with its real-time output enabled?)");
            struct timespec pause{0, 100'000'000};
            nanosleep(&pause, nullptr);
        }
        // The frame sizes are fixed from here: these labels and plates.
        startLabels_ = params_.labels;
        startPlates_.clear();
        for (const auto& p : params_.plates) startPlates_.push_back(p.id);
        bindToStart();
        names_ = plugins::applyMarkerNameMap(startLabels_, nameMap_);
        namePointers_.clear();
        for (const auto& n : names_) namePointers_.push_back(n.c_str());
        markers_.assign(3 * names_.size(), std::numeric_limits<double>::quiet_NaN());
        plates_.assign(9 * startPlates_.size(), 0.0);
        clearPlateLoads();
        frame_.reserve(startLabels_.size() + 64, startPlates_.size() + 8);
        info.num_markers = static_cast<std::uint32_t>(names_.size());
        info.marker_names = namePointers_.data();
        info.num_plates = static_cast<std::uint32_t>(startPlates_.size());
        info.nominal_rate_hz = params_.frequency / divisor_;
        // ABI 1.4: the Force component's every sample, when the plates share one analog rate.
        plateRateHz_ = params_.plates.empty() ? 0.0 : params_.plates.front().frequency;
        for (const auto& p : params_.plates) plateRateHz_ = p.frequency == plateRateHz_ ? plateRateHz_ : 0.0;
        plateSamples_.assign(9 * startPlates_.size() * RTMSK_MAX_PLATE_SAMPLES, 0.0);
        delivered_ = lost_ = 0;
        gaps_.reset();
    }

    int read(rtmsk_driver_sample& s, std::int64_t timeoutNs) override {
        if (maxFrames_ > 0 && delivered_ >= maxFrames_) return RTMSK_READ_END;
        const std::uint64_t deadline = net::monotonicNs() + static_cast<std::uint64_t>(timeoutNs > 0 ? timeoutNs : 0);
        if (!tcp_.isOpen()) {
            const std::uint64_t now = net::monotonicNs();
            if (now < nextRetryNs_) return RTMSK_READ_TIMEOUT;
            nextRetryNs_ = now + kRetryNs;
            std::string error;
            if (!setUp(error)) {
                setStatus("waiting for QTM at " + endpoint_.text + ": " + error);
                return RTMSK_READ_TIMEOUT;
            }
            bindToStart();
        }
        for (;;) {
            const std::uint64_t now = net::monotonicNs();
            const std::int64_t left = now >= deadline ? 0 : static_cast<std::int64_t>(deadline - now);
            const std::uint8_t* payload = nullptr;
            std::size_t size = 0;
            std::uint64_t arrival = 0;
            if (udp_.isOpen()) {
                if (!isTcpAlive()) return lose("QTM closed the connection");
                const int ready = net::waitReadable(udp_.get(), left);
                if (ready == 0) return timeOut();
                const ssize_t n = ::recv(udp_.get(), datagram_.data(), datagram_.size(), 0);
                arrival = net::monotonicNs();
                if (n < static_cast<ssize_t>(qtm::kHeaderBytes)) continue;  // a broken datagram: its frame number's gap counts it
                const std::uint32_t declared = datagram_[0] | datagram_[1] << 8 | datagram_[2] << 16 | static_cast<std::uint32_t>(datagram_[3]) << 24;
                const std::uint32_t type = datagram_[4] | datagram_[5] << 8 | datagram_[6] << 16 | static_cast<std::uint32_t>(datagram_[7]) << 24;
                if (declared != static_cast<std::uint32_t>(n) || type != static_cast<std::uint32_t>(qtm::PacketType::Data)) continue;
                payload = datagram_.data() + qtm::kHeaderBytes;
                size = static_cast<std::size_t>(n) - qtm::kHeaderBytes;
            } else {
                const auto r = reader_.read(tcp_.get(), left);
                if (r == qtm::PacketReader::Timeout) return timeOut();
                if (r == qtm::PacketReader::Closed) return lose("QTM closed the connection");
                if (r == qtm::PacketReader::Broken) return lose("the stream from QTM is broken (a packet size out of range)");
                const auto type = static_cast<qtm::PacketType>(reader_.getType());
                if (type == qtm::PacketType::NoMoreData) {
                    setStatus("QTM at " + endpoint_.text + " has no measurement running");
                    continue;
                }
                if (type == qtm::PacketType::Error) {
                    setStatus("QTM at " + endpoint_.text + " says: " + std::string(reader_.getText()));
                    continue;
                }
                if (type != qtm::PacketType::Data) continue;  // events, command echoes
                payload = reader_.getPayload();
                size = reader_.getPayloadSize();
                arrival = reader_.getArrivalNs();
            }
            if (const char* why = qtm::decodeData(payload, size, frame_)) {
                // Not counted here: the gap it leaves in the frame numbers counts it as lost.
                setStatus("QTM at " + endpoint_.text + ": a frame was refused: " + why);
                continue;
            }
            if (!frame_.has3d) continue;  // a force-only packet (UDP splits components): loads kept for the next frame
            if (silent_) {
                silent_ = false;
                setStatus("streaming from QTM at " + endpoint_.text + " again");
            }
            lastFrameNs_ = arrival;
            fillSample(s, arrival);
            return RTMSK_READ_SAMPLE;
        }
    }

    void stop() override {
        if (tcp_.isOpen()) sendCommand("StreamFrames Stop");
        tcp_.reset();
        udp_.reset();
    }

    const char* getStatus() override { return status_.c_str(); }

private:
    // A server that took the handshake and the StreamFrames command but sends
    // no frame (no measurement running, real-time output off) is said once, as
    // the NatNet driver says it, and its return once frames come again.
    int timeOut() {
        const std::uint64_t now = net::monotonicNs();
        if (!silent_ && now - lastFrameNs_ > kSilenceNs) {
            silent_ = true;
            setStatus("QTM at " + endpoint_.text + " accepted the stream but has sent no frame for " + std::to_string((now - lastFrameNs_) / 1000000000) +
                      " s: is a measurement running, with real-time output on?");
        }
        return RTMSK_READ_TIMEOUT;
    }

    // Connects and streams; false with the reason if QTM is not (yet) there.
    bool setUp(std::string& error) {
        const auto fail = [&](const std::string& why) {
            tcp_.reset();
            udp_.reset();
            error = why;
            return false;
        };
        tcp_.reset();
        udp_.reset();
        reader_.reset();
        tcp_ = net::connectTcp(endpoint_, 100'000'000, error);
        if (!tcp_.isOpen()) return false;
        const std::uint64_t deadline = net::monotonicNs() + kHandshakeNs;
        std::string text;
        if (!awaitText(qtm::PacketType::Command, deadline, text, error)) return fail(error);
        if (text.rfind(qtm::kWelcome, 0) != 0) return fail("QTM refused the connection: " + text);
        if (!sendCommand("Version " + protocol_) || !awaitText(qtm::PacketType::Command, deadline, text, error)) return fail(error);
        if (text.rfind("Version set to", 0) != 0) return fail("QTM does not speak protocol " + protocol_ + ": " + text);
        if (!sendCommand(force_ == "none" ? "GetParameters General 3D" : "GetParameters General 3D Force") ||
            !awaitText(qtm::PacketType::Xml, deadline, text, error))
            return fail(error.empty() ? "no parameters: " + text : error);
        qtm::Parameters fresh;
        try {
            qtm::parseParameters(text, fresh, "QTM at " + endpoint_.text);
        } catch (const std::exception& e) {
            return fail(e.what());
        }
        if (!fresh.hasGeneral || !fresh.has3d) return fail("QTM sent no General or 3D parameters (is a 3D project loaded?)");
        params_ = fresh;
        std::string stream = "StreamFrames " + (divisor_ == 1 ? std::string("AllFrames") : "FrequencyDivisor:" + std::to_string(divisor_));
        if (udpPort_ != 0) {
            try {
                udp_ = net::openUdp(net::resolve("0.0.0.0", udpPort_));
            } catch (const std::exception& e) {
                return fail(e.what());
            }
            datagram_.resize(65536);
            stream += " UDP:" + std::to_string(udpPort_);
        }
        stream += residuals_ ? " 3DRes" : " 3D";
        if (force_ != "none") stream += " " + force_;
        if (!sendCommand(stream)) return fail("could not send StreamFrames");
        gaps_.forgetLast();
        lastFrameNs_ = net::monotonicNs();
        silent_ = false;
        setStatus("streaming from QTM at " + endpoint_.text + " (protocol " + protocol_ + ", " + std::to_string(params_.labels.size()) +
                  " labels, " + std::to_string(params_.plates.size()) + " plates, " + formatRate(params_.frequency / divisor_) + " Hz)");
        return true;
    }

    static std::string formatRate(double hz) {
        char b[32];
        std::snprintf(b, sizeof b, "%g", hz);
        return b;
    }

    // The next packet of `type`, skipping events and data; an Error packet ends the wait with its text.
    bool awaitText(qtm::PacketType type, std::uint64_t deadline, std::string& text, std::string& error) {
        for (;;) {
            const std::uint64_t now = net::monotonicNs();
            if (now >= deadline) {
                error = "QTM did not answer in time";
                return false;
            }
            const auto r = reader_.read(tcp_.get(), static_cast<std::int64_t>(deadline - now));
            if (r == qtm::PacketReader::Timeout) continue;
            if (r != qtm::PacketReader::Packet) {
                error = r == qtm::PacketReader::Closed ? "QTM closed the connection" : "the stream from QTM is broken";
                return false;
            }
            const auto got = static_cast<qtm::PacketType>(reader_.getType());
            if (got == qtm::PacketType::Error) {
                error = "QTM answered with an error: " + std::string(reader_.getText());
                return false;
            }
            if (got == type) {
                text = std::string(reader_.getText());
                error.clear();
                return true;
            }
        }
    }

    bool sendCommand(const std::string& command) {
        out_.clear();
        qtm::appendString(out_, qtm::PacketType::Command, command);
        return net::sendAll(tcp_.get(), out_.data(), out_.size(), 200'000'000);
    }

    bool isTcpAlive() {
        char b;
        const ssize_t n = ::recv(tcp_.get(), &b, 1, MSG_PEEK | MSG_DONTWAIT);
        if (n > 0) {  // a command response or event on the TCP side: consume it, not ours to act on
            reader_.read(tcp_.get(), 0);
            return true;
        }
        return n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK);
    }

    int lose(const std::string& why) {
        tcp_.reset();
        udp_.reset();
        nextRetryNs_ = net::monotonicNs() + kRetryNs;
        setStatus("waiting for QTM at " + endpoint_.text + ": " + why);
        clearPlateLoads();
        return RTMSK_READ_TIMEOUT;
    }

    // Where the labels and plates of the (re)connected QTM are in the frames sized at start().
    void bindToStart() {
        std::map<std::string, int> index;
        for (std::size_t k = 0; k < params_.labels.size(); ++k) index.emplace(params_.labels[k], static_cast<int>(k));
        labelSource_.assign(startLabels_.size(), -1);
        for (std::size_t k = 0; k < startLabels_.size(); ++k)
            if (auto it = index.find(startLabels_[k]); it != index.end()) labelSource_[k] = it->second;
        plateSource_.assign(startPlates_.size(), -1);
        for (std::size_t k = 0; k < startPlates_.size(); ++k)
            for (std::size_t j = 0; j < params_.plates.size(); ++j)
                if (params_.plates[j].id == startPlates_[k]) plateSource_[k] = static_cast<int>(j);
    }

    void clearPlateLoads() {
        for (std::size_t k = 0; k < startPlates_.size(); ++k) setPlateUnloaded(k);
    }
    void setPlateUnloaded(std::size_t k) {
        double* out = &plates_[9 * k];
        for (int v = 0; v < 9; ++v) out[v] = 0;
        if (plateSource_.size() > k && plateSource_[k] >= 0) {
            const Eigen::Vector3d x = labToModel_ * params_.plates[static_cast<std::size_t>(plateSource_[k])].center;
            for (int a = 0; a < 3; ++a) out[3 + a] = x[a];
        }
    }

    void fillSample(rtmsk_driver_sample& s, std::uint64_t arrival) {
        gaps_.update(frame_.frameNumber, divisor_);
        const double nan = std::numeric_limits<double>::quiet_NaN();
        for (std::size_t k = 0; k < labelSource_.size(); ++k) {
            const int src = labelSource_[k];
            Eigen::Vector3d lab(nan, nan, nan);
            if (src >= 0 && static_cast<std::uint32_t>(src) < frame_.markerCount)
                lab = Eigen::Vector3d(frame_.xyz[3 * src], frame_.xyz[3 * src + 1], frame_.xyz[3 * src + 2]).cast<double>() * kQtmLengthToMetres;
            const Eigen::Vector3d model = labToModel_ * lab;
            for (int a = 0; a < 3; ++a) markers_[3 * k + static_cast<std::size_t>(a)] = model[a];
        }
        plateSampleCount_ = 0;
        if (frame_.hasForce) {
            fillPlateSamples();
            for (std::size_t k = 0; k < plateSource_.size(); ++k) {
                const qtm::PlateForce* f = findForce(k);
                if (!f || f->count == 0) continue;  // no new sample: the last load holds
                if (!measurePlate(k, f->getLast(), &plates_[9 * k])) setPlateUnloaded(k);  // QTM's "no force data" for this plate
            }
        }
        s.frame_number = frame_.frameNumber;
        s.device_time_s = static_cast<double>(frame_.timestampUs) * 1e-6;
        s.markers = markers_.data();
        s.plates = plates_.empty() ? nullptr : plates_.data();
        if (RTMSK_SAMPLE_HAS(s, plate_samples) && plateSampleCount_ > 0) {
            s.plate_sample_count = plateSampleCount_;
            s.plate_sample_interval_s = 1 / plateRateHz_;
            s.plate_samples = plateSamples_.data();
        }
        if (RTMSK_SAMPLE_HAS(s, lost_frames)) {
            s.arrival_ns = arrival;
            s.lost_frames = lost_ + gaps_.getLost();
        }
        ++delivered_;
    }

    // [rt] The frame's force samples of every plate (ABI 1.4), when each
    // plate of the start carried the same number this frame at one rate;
    // otherwise none (plates[] alone). QTM's "no force data" (NaN) stays NaN.
    void fillPlateSamples() {
        if (plateRateHz_ <= 0 || plateSource_.empty()) return;
        std::uint32_t count = 0;
        for (std::size_t k = 0; k < plateSource_.size(); ++k) {
            const qtm::PlateForce* f = findForce(k);
            if (!f || f->kept == 0 || (k > 0 && f->kept != count)) return;
            count = f->kept;
        }
        for (std::size_t k = 0; k < plateSource_.size(); ++k) {
            const qtm::PlateForce& f = *findForce(k);
            for (std::uint32_t j = 0; j < count; ++j) {
                double* out = &plateSamples_[9 * (j * plateSource_.size() + k)];
                if (!measurePlate(k, f.samples + 9 * j, out)) std::fill(out, out + 9, std::numeric_limits<double>::quiet_NaN());
            }
        }
        plateSampleCount_ = count;
    }
    // [rt] One force sample of start plate k (QTM's plate frame) as the ABI's
    // load; false, out untouched, when it is not finite (QTM's "no force data").
    bool measurePlate(std::size_t k, const float* v, double* out) const {
        const Eigen::Vector3d force = Eigen::Vector3f(v[0], v[1], v[2]).cast<double>(), moment = Eigen::Vector3f(v[3], v[4], v[5]).cast<double>();
        if (!force.allFinite() || !moment.allFinite()) return false;
        const qtm::Plate& plate = params_.plates[static_cast<std::size_t>(plateSource_[k])];
        const plugins::PlateMeasurement m{plate.plateToLab * force, plate.plateToLab * moment, plate.center, plate.plateToLab.col(2)};
        plugins::calcPlateLoad(m, labToModel_, minLoad_, out);
        return true;
    }
    // This frame's force of start plate k; nullptr when it has none.
    const qtm::PlateForce* findForce(std::size_t k) const {
        if (plateSource_[k] < 0) return nullptr;
        const int id = params_.plates[static_cast<std::size_t>(plateSource_[k])].id;
        for (std::uint32_t j = 0; j < frame_.plateCount; ++j)
            if (frame_.plates[j].id == static_cast<std::uint32_t>(id)) return &frame_.plates[j];
        return nullptr;
    }

    void setStatus(const std::string& text) { status_ = text; }  // the host prints it when it changes

    std::string host_ = "127.0.0.1", protocol_ = "1.20", force_ = "ForceSingle";
    double plateRateHz_ = 0;           // the plates' common analog rate (0: they differ, no samples delivered)
    std::vector<double> plateSamples_;  // ABI 1.4: per frame up to RTMSK_MAX_PLATE_SAMPLES x plates x 9
    std::uint32_t plateSampleCount_ = 0;
    std::uint16_t port_ = qtm::kDefaultPort, udpPort_ = 0;
    std::uint32_t divisor_ = 1;
    bool residuals_ = false;
    Eigen::Matrix3d labToModel_ = Eigen::Matrix3d::Identity();
    std::map<std::string, std::string> nameMap_;
    double minLoad_ = 20.0;
    std::int64_t connectTimeoutNs_ = 10'000'000'000;
    long long maxFrames_ = 0, delivered_ = 0;

    net::Endpoint endpoint_;
    net::Fd tcp_, udp_;
    qtm::PacketReader reader_;
    qtm::Parameters params_;
    qtm::Frame frame_;
    std::vector<std::uint8_t> out_, datagram_;
    std::vector<std::string> startLabels_, names_;
    std::vector<int> startPlates_, labelSource_, plateSource_;
    std::vector<const char*> namePointers_;
    std::vector<double> markers_, plates_;
    std::uint64_t lost_ = 0, nextRetryNs_ = 0;
    std::uint64_t lastFrameNs_ = 0;  // when the last frame arrived (or streaming was asked for)
    bool silent_ = false;            // the silence has been said
    rtmsk::plugins::FrameGapCounter gaps_;  // QTM's frame numbers: gaps, and restarts of its counter
    std::string status_;
};

}  // namespace

RTMSK_EXPORT_DRIVER(QtmDriver, "qualisys", "1.0")
