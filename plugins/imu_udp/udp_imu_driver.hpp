#pragma once
// The driver of wireless IMUs that stream over UDP, one device per sensor,
// each on a UDP port of its own, each stamping its messages with its own
// clock: everything but the bytes on the wire, shared by the x-IMU3 and
// NGIMU drivers (a Protocol supplies the decoder). Delivers ABI 1.3
// orientations (the device AHRS's sensor frame in its Earth frame, R_ES: the
// ABI's R_WS) with angular velocities (deg/s from the device, sent as rad/s)
// and accelerations (g, sent as m/s^2 at 9.80665).
//
// The driver only listens: set each device to send to this PC, each on a
// port of its own; it sends the devices nothing.
//
// Time: each sensor's stamps are mapped to this host's clock by a
// ClockAlignment of its own (the windowed minimum-delay fit the camera
// drivers' stamps get; plugins/host/clock_alignment.hpp). A frame is due for
// each orientation message of the reference sensor (the first listed, or
// `reference`): at its aligned time T, every sensor gives its sample within a
// quarter period of T (the same instant, to the alignment's accuracy), or the
// slerp of its two samples around T, or nothing (NaN: the pipeline tracks the
// others and counts it). The frame waits for the other sensors' samples at
// most max_wait_ms after the reference's arrived. The frame's device time is
// the reference's stamp; gaps in a sensor's stamps are its dropouts, counted
// per sensor in the status line; the reference's, and messages refused as
// broken, are the sample's lost frames. Two sensors' network delays differing
// is the one error the one-way alignment cannot see.
//
// Options: sensors (required: "name=port,name=port,..."; the names are the
// model's IMU names, e.g. pelvis_imu=9000), address (the local address to
// listen on, 0.0.0.0), reference (the sensor that paces frames), rate (Hz,
// 0 = learned from the reference's stamps), max_wait_ms (5), max_frames (0).
//
// A Protocol has: kDevice (the device's name, for messages), a Decoder with
// reset(), and process(decoder, bytes, size, onReading(const ImuReading&),
// onError(const char* why)).
#include <arpa/inet.h>

#include <sys/socket.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cerrno>
#include <cstring>
#include <array>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "plugins/host/clock_alignment.hpp"
#include "plugins/net/socket.hpp"
#include "rtmsk/driver_sdk.hpp"

namespace rtmsk::plugins {

// One decoded message, whatever the protocol.
struct ImuReading {
    enum class Kind { Orientation, Inertial } kind = Kind::Orientation;
    double deviceS = 0;                    // the device's own clock
    std::array<double, 4> q{1, 0, 0, 0};  // w, x, y, z: R_ES
    std::array<double, 3> gyroscopeDegPerS{}, accelerometerG{};  // sensor frame
};

namespace udp_imu {

constexpr double kStandardGravity = 9.80665;  // m/s^2 per g
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::uint64_t kSilenceNs = 2'000'000'000;

// The last N entries, newest first.
template <class T, int N>
class History {
public:
    void push(const T& v) {
        next_ = (next_ + 1) % N;
        items_[static_cast<std::size_t>(next_)] = v;
        count_ = std::min(count_ + 1, N);
    }
    int size() const { return count_; }
    const T& get(int newestFirst) const { return items_[static_cast<std::size_t>((next_ - newestFirst + N) % N)]; }
    void clear() { count_ = 0; }

private:
    std::array<T, N> items_{};
    int next_ = 0, count_ = 0;
};

// The period of a stream, as the median of its last stamp intervals.
class PeriodEstimate {
public:
    void add(double interval) {
        if (!(interval > 0 && interval < 1)) return;
        recent_.push(interval);
        std::array<double, kCount> sorted{};
        const int n = recent_.size();
        for (int i = 0; i < n; ++i) sorted[static_cast<std::size_t>(i)] = recent_.get(i);
        std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.begin() + n);
        median_ = sorted[static_cast<std::size_t>(n / 2)];
    }
    double get() const { return median_; }  // 0 until an interval is in

private:
    static constexpr int kCount = 15;
    History<double, kCount> recent_;
    double median_ = 0;
};

struct OrientationSample {
    double deviceS = 0;
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
};
struct InertialSample {
    double deviceS = 0;
    std::array<double, 6> values{};  // rad/s, then m/s^2
};

template <class Decoder>
struct Sensor {
    std::string name;
    std::uint16_t port = 0;
    net::Fd socket;
    Decoder decoder;
    plugins::ClockAlignment clock;
    std::uint64_t clockResets = 0;
    History<OrientationSample, 16> orientations;
    History<InertialSample, 16> inertial;
    PeriodEstimate period;
    double lastDeviceS = 0;
    bool hasLast = false;
    std::uint64_t received = 0, dropouts = 0, refused = 0, lastArrivalNs = 0;
    in_addr source{};  // the host its datagrams are taken from (option `source`, else the first sender)
    bool hasSource = false;

    double calcHostNs(double deviceS) const { return static_cast<double>(clock.calcHostNs(deviceS)); }
};

}  // namespace udp_imu

template <class Protocol>
class UdpImuDriver final : public DriverBase {
    using Sensor = udp_imu::Sensor<typename Protocol::Decoder>;
    using OrientationSample = udp_imu::OrientationSample;
    using InertialSample = udp_imu::InertialSample;
    template <class T, int N>
    using History = udp_imu::History<T, N>;

public:
    void configure(const std::string& key, const std::string& value) override {
        if (key == "sensors") parseSensors(value);
        else if (key == "address") address_ = value;
        else if (key == "source") {
            configuredSource_ = net::resolve(value, 0).address.sin_addr;
            hasConfiguredSource_ = true;
        }
        else if (key == "reference") referenceName_ = value;
        else if (key == "rate") rate_ = parseNumberOption(key, value, 0, 100000);
        else if (key == "max_wait_ms") maxWaitNs_ = static_cast<std::uint64_t>(parseNumberOption(key, value, 0, 1000) * 1e6);
        else if (key == "max_frames") maxFrames_ = parseIntegerOption(key, value, 0, 1LL << 50);
        else throw std::invalid_argument("unknown option '" + key + "' (known: sensors, address, source, reference, rate, max_wait_ms, max_frames)");
    }

    void start(rtmsk_driver_info& info) override {
        if (sensors_.empty()) throw std::invalid_argument("option 'sensors' is required: \"name=port,...\", one UDP port per " + std::string(Protocol::kDevice) + ", e.g. \"pelvis_imu=9000,torso_imu=9001\"");
        reference_ = 0;
        if (!referenceName_.empty()) {
            const auto it = std::find_if(sensors_.begin(), sensors_.end(), [&](const Sensor& s) { return s.name == referenceName_; });
            if (it == sensors_.end()) throw std::invalid_argument("reference='" + referenceName_ + "' is not one of the sensors");
            reference_ = static_cast<std::size_t>(it - sensors_.begin());
        }
        polls_.clear();
        names_.clear();
        for (Sensor& s : sensors_) {
            s.hasSource = false;
            try {
                s.socket = net::openUdp(net::resolve(address_, s.port));
            } catch (const std::exception& e) {
                throw std::runtime_error(std::string(Protocol::kDevice) + " " + s.name + ": cannot listen on UDP " + address_ + ":" + std::to_string(s.port) + ": " + e.what());
            }
            s.decoder.reset();
            s.clock = {};
            s.clockResets = 0;
            s.orientations.clear();
            s.inertial.clear();
            s.period = {};
            s.hasLast = false;
            s.received = s.dropouts = s.refused = s.lastArrivalNs = 0;
            polls_.push_back({s.socket.get(), POLLIN, 0});
            names_.push_back(s.name.c_str());
        }
        const std::size_t n = sensors_.size();
        orientationValues_.assign(4 * n, udp_imu::kNaN);
        angularVelocities_.assign(3 * n, udp_imu::kNaN);
        accelerations_.assign(3 * n, udp_imu::kNaN);
        buffer_.resize(65536);
        pending_.clear();
        frameNumber_ = 0;
        lost_ = delivered_ = 0;
        lastReported_ = ~std::uint64_t{0};
        info.num_markers = 0;
        info.marker_names = nullptr;
        info.num_plates = 0;
        info.nominal_rate_hz = rate_;
        info.num_orientations = static_cast<std::uint32_t>(n);
        info.orientation_names = names_.data();
        updateStatus(net::monotonicNs(), true);
    }

    int read(rtmsk_driver_sample& s, std::int64_t timeoutNs) override {
        if (maxFrames_ > 0 && delivered_ >= maxFrames_) return RTMSK_READ_END;
        const std::uint64_t deadline = net::monotonicNs() + static_cast<std::uint64_t>(std::max<std::int64_t>(timeoutNs, 0));
        for (;;) {
            receiveAll();
            std::uint64_t now = net::monotonicNs();
            updateStatus(now, false);
            std::uint64_t wakeAt = deadline;
            if (pending_.size() > 0) {
                const Pending& p = pending_.get(pending_.size() - 1);  // the oldest
                const double t = sensors_[reference_].calcHostNs(p.deviceS);
                if (now >= p.arrivalNs + maxWaitNs_ || isComplete(t)) {
                    fill(s, p, t);
                    pending_.dropOldest();
                    return RTMSK_READ_SAMPLE;
                }
                wakeAt = std::min(wakeAt, p.arrivalNs + maxWaitNs_);
            }
            if (now >= deadline) return RTMSK_READ_TIMEOUT;
            if (net::pollFds(polls_.data(), polls_.size(), static_cast<std::int64_t>(wakeAt > now ? wakeAt - now : 0)) < 0)
                throw std::runtime_error("waiting for the " + std::string(Protocol::kDevice) + " sockets failed: " + std::strerror(errno));
        }
    }

    void stop() override {
        for (Sensor& s : sensors_) s.socket.reset();
    }

    const char* getStatus() override { return status_.data(); }

private:
    struct Pending {
        double deviceS = 0;
        std::uint64_t arrivalNs = 0, frameNumber = 0;
        Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    };
    // Reference messages waiting to become frames, oldest last.
    class PendingQueue {
    public:
        bool push(const Pending& p) {
            const bool full = count_ == kCapacity;
            history_.push(p);
            count_ = std::min(count_ + 1, kCapacity);
            return !full;
        }
        int size() const { return count_; }
        const Pending& get(int newestFirst) const { return history_.get(newestFirst); }
        void dropOldest() { --count_; }
        void clear() { count_ = 0, history_.clear(); }

    private:
        static constexpr int kCapacity = 32;
        History<Pending, kCapacity> history_;
        int count_ = 0;
    };

    void parseSensors(const std::string& text) {
        sensors_.clear();
        std::set<std::string> names;
        std::set<std::uint16_t> ports;
        std::stringstream in(text);
        for (std::string item; std::getline(in, item, ',');) {
            item.erase(0, item.find_first_not_of(" \t"));
            item.erase(item.find_last_not_of(" \t") + 1);
            const auto eq = item.find('=');
            if (item.empty() || eq == std::string::npos || eq == 0)
                throw std::invalid_argument("sensors: '" + item + "' is not name=port (e.g. pelvis_imu=9000)");
            Sensor s;
            s.name = item.substr(0, eq);
            s.port = static_cast<std::uint16_t>(parseIntegerOption("sensors: " + s.name, item.substr(eq + 1), 1, 65535));
            if (!names.insert(s.name).second) throw std::invalid_argument("sensors: '" + s.name + "' is listed twice");
            if (!ports.insert(s.port).second) throw std::invalid_argument("sensors: port " + std::to_string(s.port) + " is given to two sensors");
            sensors_.push_back(std::move(s));
        }
        if (sensors_.empty()) throw std::invalid_argument("sensors: no sensor given");
    }

    // Every datagram waiting on every socket, decoded.
    void receiveAll() {
        for (std::size_t k = 0; k < sensors_.size(); ++k) {
            Sensor& s = sensors_[k];
            for (;;) {
                const net::Datagram d = net::receiveFrom(s.socket.get(), buffer_.data(), buffer_.size(), MSG_DONTWAIT);
                const ssize_t n = d.bytes;
                if (n <= 0) break;
                const std::uint64_t arrival = net::monotonicNs();
                // Only the device's datagrams: from the configured `source`, else
                // from the host the first one came from. Others are dropped,
                // counted, and said once.
                if (!s.hasSource) {
                    s.source = hasConfiguredSource_ ? configuredSource_ : d.from;
                    s.hasSource = true;
                }
                if (d.from.s_addr != s.source.s_addr) {
                    if (foreign_++ == 0) foreignHost_ = d.from;
                    continue;
                }
                Protocol::process(
                    s.decoder, buffer_.data(), static_cast<std::size_t>(n), [&](const ImuReading& m) { onReading(k, m, arrival); },
                    [&](const char*) {
                        ++s.refused;
                        ++lost_;
                    });
            }
        }
    }

    void onReading(std::size_t k, const ImuReading& m, std::uint64_t arrival) {
        Sensor& s = sensors_[k];
        if (!std::isfinite(m.deviceS)) {
            ++s.refused;
            ++lost_;
            return;
        }
        if (m.kind == ImuReading::Kind::Inertial) {
            InertialSample i;
            i.deviceS = m.deviceS;
            for (std::size_t a = 0; a < 3; ++a) {
                i.values[a] = m.gyroscopeDegPerS[a] * M_PI / 180;
                i.values[3 + a] = m.accelerometerG[a] * udp_imu::kStandardGravity;
            }
            s.inertial.push(i);
            return;
        }
        const double t = m.deviceS;
        s.clock.update(t, arrival);
        if (s.clock.getResets() != s.clockResets) {  // the device restarted: its old stamps are another clock's
            s.clockResets = s.clock.getResets();
            s.orientations.clear();
            s.inertial.clear();
            s.hasLast = false;
            if (k == reference_) pending_.clear();
        }
        std::uint64_t step = 1;
        if (s.hasLast) {
            const double interval = t - s.lastDeviceS;
            const double period = rate_ > 0 ? 1 / rate_ : s.period.get();
            if (period > 0 && interval > 1.5 * period) {
                step = static_cast<std::uint64_t>(std::llround(interval / period));
                s.dropouts += step - 1;
                if (k == reference_) lost_ += step - 1;
            }
            s.period.add(interval);
        }
        s.lastDeviceS = t;
        s.hasLast = true;
        ++s.received;
        s.lastArrivalNs = arrival;
        const Eigen::Quaterniond q(m.q[0], m.q[1], m.q[2], m.q[3]);
        s.orientations.push({t, q});
        if (k == reference_) {
            frameNumber_ += step;
            if (!pending_.push({t, arrival, frameNumber_, q})) ++lost_;  // a frame nobody read in time: the oldest went
        }
    }

    double getTolerance() const {
        const double period = rate_ > 0 ? 1 / rate_ : sensors_[reference_].period.get();
        return period > 0 ? 0.25 * period * 1e9 : 1e6;
    }

    // Every sensor has a sample at or after T, to the tolerance.
    bool isComplete(double t) const {
        const double tolerance = getTolerance();
        for (const Sensor& s : sensors_)
            if (s.orientations.size() == 0 || s.calcHostNs(s.orientations.get(0).deviceS) < t - tolerance) return false;
        return true;
    }

    void fill(rtmsk_driver_sample& out, const Pending& p, double t) {
        const double tolerance = getTolerance();
        for (std::size_t k = 0; k < sensors_.size(); ++k) {
            const Sensor& s = sensors_[k];
            Eigen::Quaterniond q(udp_imu::kNaN, udp_imu::kNaN, udp_imu::kNaN, udp_imu::kNaN);
            if (k == reference_) q = p.q;
            else calcOrientationAt(s, t, tolerance, q);
            orientationValues_[4 * k] = q.w(), orientationValues_[4 * k + 1] = q.x(), orientationValues_[4 * k + 2] = q.y(), orientationValues_[4 * k + 3] = q.z();
            const InertialSample* nearest = nullptr;
            double best = tolerance;
            for (int i = 0; i < s.inertial.size(); ++i) {
                const double d = std::abs(s.calcHostNs(s.inertial.get(i).deviceS) - t);
                if (d <= best) best = d, nearest = &s.inertial.get(i);
            }
            for (std::size_t a = 0; a < 3; ++a) {
                angularVelocities_[3 * k + a] = nearest ? nearest->values[a] : udp_imu::kNaN;
                accelerations_[3 * k + a] = nearest ? nearest->values[3 + a] : udp_imu::kNaN;
            }
        }
        out.frame_number = p.frameNumber;
        out.device_time_s = p.deviceS;
        out.markers = nullptr;
        out.plates = nullptr;
        out.arrival_ns = p.arrivalNs;
        out.lost_frames = lost_;
        out.orientations = orientationValues_.data();
        out.angular_velocities = angularVelocities_.data();
        out.accelerations = accelerations_.data();
        ++delivered_;
    }

    // The sample within the tolerance of T, else the slerp of the two around it; false (q untouched) if neither.
    static bool calcOrientationAt(const Sensor& s, double t, double tolerance, Eigen::Quaterniond& q) {
        const double maxGap = 2.5 * (s.period.get() > 0 ? s.period.get() * 1e9 : 4 * tolerance);
        double best = tolerance;
        int nearest = -1;
        for (int i = 0; i < s.orientations.size(); ++i) {
            const double d = std::abs(s.calcHostNs(s.orientations.get(i).deviceS) - t);
            if (d <= best) best = d, nearest = i;
        }
        if (nearest >= 0) {
            q = s.orientations.get(nearest).q;
            return true;
        }
        for (int i = 0; i + 1 < s.orientations.size(); ++i) {
            const double after = s.calcHostNs(s.orientations.get(i).deviceS), before = s.calcHostNs(s.orientations.get(i + 1).deviceS);
            if (before < t && t < after) {
                if (after - before > maxGap) return false;
                q = s.orientations.get(i + 1).q.slerp((t - before) / (after - before), s.orientations.get(i).q);
                return true;
            }
        }
        return false;
    }

    // Rebuilt in place when the counts change: no allocation on the read path.
    void updateStatus(std::uint64_t now, bool force) {
        std::uint64_t signature = 0;
        for (const Sensor& s : sensors_) signature = signature * 1000003 + s.dropouts * 31 + s.refused * 7 + (isSilent(s, now) ? 1 : 0);
        signature = signature * 1000003 + (foreign_ ? 1 + static_cast<std::uint64_t>(std::log10(static_cast<double>(foreign_))) : 0);
        if (!force && signature == lastReported_) return;
        lastReported_ = signature;
        std::size_t at = 0;
        auto put = [&](const char* format, auto... args) {
            if (at < status_.size()) at += static_cast<std::size_t>(std::max(0, std::snprintf(status_.data() + at, status_.size() - at, format, args...)));
        };
        put("%s: %zu sensors on UDP %s", Protocol::kDevice, sensors_.size(), address_.c_str());
        int silent = 0;
        for (const Sensor& s : sensors_)
            if (isSilent(s, now) && silent++ < 4) put("%s %s (port %u)", silent == 1 ? "; waiting for" : "", s.name.c_str(), static_cast<unsigned>(s.port));
        if (silent > 4) put(" and %d more", silent - 4);
        if (silent == 0) put("; all streaming");
        if (foreign_) {
            char host[INET_ADDRSTRLEN] = {};
            inet_ntop(AF_INET, &foreignHost_, host, sizeof host);
            put("; ignoring %llu datagram(s) from other hosts than the devices' (first %s)", static_cast<unsigned long long>(foreign_), host);
        }
        bool first = true;
        for (const Sensor& s : sensors_) {
            if (!s.dropouts && !s.refused) continue;
            put("%s %s %llu", first ? "; dropouts:" : ",", s.name.c_str(), static_cast<unsigned long long>(s.dropouts));
            if (s.refused) put(" (+%llu refused)", static_cast<unsigned long long>(s.refused));
            first = false;
        }
    }
    static bool isSilent(const Sensor& s, std::uint64_t now) { return s.received == 0 || now - s.lastArrivalNs > udp_imu::kSilenceNs; }

    std::vector<Sensor> sensors_;
    std::string address_ = "0.0.0.0", referenceName_;
    in_addr configuredSource_{}, foreignHost_{};  // `source`; the first other host heard from
    bool hasConfiguredSource_ = false;
    std::uint64_t foreign_ = 0;  // datagrams from another host than the device's, dropped
    std::size_t reference_ = 0;
    double rate_ = 0;
    std::uint64_t maxWaitNs_ = 5'000'000;
    long long maxFrames_ = 0, delivered_ = 0;

    std::vector<pollfd> polls_;
    std::vector<const char*> names_;
    std::vector<std::uint8_t> buffer_;
    std::vector<double> orientationValues_, angularVelocities_, accelerations_;
    PendingQueue pending_;
    std::uint64_t frameNumber_ = 0, lost_ = 0, lastReported_ = 0;
    std::array<char, 1024> status_{};
};

}  // namespace rtmsk::plugins
