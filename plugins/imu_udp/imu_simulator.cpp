#include "plugins/imu_udp/imu_simulator.hpp"

#include <sys/socket.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "plugins/ngimu/ngimu_protocol.hpp"
#include "plugins/ximu3/ximu3_protocol.hpp"

namespace rtmsk::plugins {

ImuSimulator::ImuSimulator(const QuaternionTable& table, const ImuSimulatorOptions& options) : table_(table), options_(options) {
    const Eigen::Index rows = table.table.time.size();
    if (rows == 0 || table.table.labels.empty()) throw std::runtime_error(table.table.file + ": no orientations to serve");
    if (options.dropEvery > 0 && (options.dropRun < 1 || options.dropRun > options.dropEvery))
        throw std::invalid_argument("IMU simulator: dropRun " + std::to_string(options.dropRun) + " is not from 1 to dropEvery (" +
                                    std::to_string(options.dropEvery) + ")");
    for (std::size_t k = 0; k < table.table.labels.size(); ++k) {
        const std::size_t port = k < options.ports.size() ? options.ports[k] : options.firstPort + k;
        if (port == 0 || port > 65535)
            throw std::invalid_argument("IMU simulator: no port for sensor " + table.table.labels[k] + " (ports from " +
                                        std::to_string(options.firstPort) + " do not fit " + std::to_string(table.table.labels.size()) + " sensors)");
        ports_.push_back(static_cast<std::uint16_t>(port));
    }
    const double span = table.table.time[rows - 1] - table.table.time[0];
    rate_ = rows > 1 && span > 0 ? static_cast<double>(rows - 1) / span : 100.0;
    lapSeconds_ = span + 1 / rate_;
    for (std::size_t k = 0; k < table.table.labels.size(); ++k) {
        sockets_.push_back(net::openUdp(net::resolve("0.0.0.0", 0)));
        targets_.push_back(net::resolve(options.host, ports_[k]));
    }
}

std::string ImuSimulator::getSensorsOption() const {
    std::string text;
    for (std::size_t k = 0; k < table_.table.labels.size(); ++k)
        text += (k ? "," : "") + table_.table.labels[k] + "=" + std::to_string(ports_[k]);
    return text;
}

double ImuSimulator::calcDeviceSeconds(std::size_t sensor, double t) const {
    const double offset = sensor < options_.clockOffsetS.size() ? options_.clockOffsetS[sensor] : 1000 + 37.25 * static_cast<double>(sensor);
    const double drift = sensor < options_.driftPpm.size() ? options_.driftPpm[sensor] : 30 * (static_cast<double>(sensor) - 3.5);
    return offset + t * (1 + drift * 1e-6);
}

bool ImuSimulator::isDropped(std::size_t sensor, std::uint64_t sample) const {
    return options_.dropEvery > 0 && static_cast<int>(sensor) == options_.dropSensor &&
           sample % static_cast<std::uint64_t>(options_.dropEvery) < static_cast<std::uint64_t>(options_.dropRun);
}

void ImuSimulator::run(const std::atomic<bool>& stop) {
    const auto rows = static_cast<std::uint64_t>(table_.table.time.size());
    const std::size_t sensors = table_.table.labels.size();
    const double first = table_.table.time[0];
    std::vector<bool> ascii(sensors, false);
    for (int k : options_.asciiSensors)
        if (k >= 0 && static_cast<std::size_t>(k) < sensors) ascii[static_cast<std::size_t>(k)] = true;
    std::vector<double> phase(sensors, 0.0);
    for (std::size_t k = 0; k < sensors && k < options_.phaseS.size(); ++k) phase[k] = std::clamp(options_.phaseS[k], 0.0, 0.999 / rate_);
    std::vector<std::size_t> order(sensors);  // by phase: the order they send in within a row
    for (std::size_t k = 0; k < sensors; ++k) order[k] = k;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return phase[a] < phase[b]; });
    std::vector<std::uint8_t> out;
    const std::uint64_t start = net::monotonicNs();
    auto waitUntil = [&](double t) {
        if (options_.speed <= 0) return;
        const std::uint64_t due = start + static_cast<std::uint64_t>(t / options_.speed * 1e9);
        while (!stop.load()) {
            const std::uint64_t now = net::monotonicNs();
            if (now >= due) break;
            std::this_thread::sleep_for(std::chrono::nanoseconds(std::min<std::uint64_t>(due - now, 50'000'000)));
        }
    };
    for (std::uint64_t sample = 0; !stop.load(); ++sample) {
        if (!options_.loop && sample >= rows) break;
        const auto row = static_cast<Eigen::Index>(sample % rows);
        const double t = table_.table.time[row] - first + static_cast<double>(sample / rows) * lapSeconds_;
        const Eigen::Index nextRow = row + 1 < static_cast<Eigen::Index>(rows) ? row + 1 : row;
        const double dt = nextRow != row ? table_.table.time[nextRow] - table_.table.time[row] : 1 / rate_;
        for (std::size_t k : order) {
            waitUntil(t + phase[k]);
            const Eigen::Quaterniond& at = table_.at(row, k);
            const Eigen::Quaterniond& after = table_.at(nextRow, k);
            if (!std::isfinite(at.w()) || isDropped(k, sample)) continue;
            const bool hasAfter = std::isfinite(after.w()) && nextRow != row;
            if (phase[k] > 0 && !hasAfter) continue;  // nothing to sample between
            const Eigen::Quaterniond q = phase[k] > 0 ? at.slerp(phase[k] / dt, after) : at;
            const double deviceS = calcDeviceSeconds(k, t + phase[k]);
            Eigen::Vector3d gyroscope = Eigen::Vector3d::Zero();  // deg/s, sensor frame
            if (hasAfter) {
                const Eigen::AngleAxisd turn(at.conjugate() * after);
                gyroscope = turn.axis() * turn.angle() / dt * 180 / M_PI;
            }
            const Eigen::Vector3d up = q.conjugate() * Eigen::Vector3d::UnitZ();  // specific force at rest: 1 g up, sensor frame
            out.clear();
            if (options_.protocol == ImuSimulatorOptions::Protocol::Ngimu) {
                ngimu::SensorsMessage sensors;
                for (int a = 0; a < 3; ++a) {
                    sensors.gyroscopeDegPerS[static_cast<std::size_t>(a)] = static_cast<float>(gyroscope[a]);
                    sensors.accelerometerG[static_cast<std::size_t>(a)] = static_cast<float>(up[a]);
                }
                sensors.barometerHpa = 1013.25f;
                const ngimu::QuaternionMessage quaternion{0, {static_cast<float>(q.w()), static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())}};
                ngimu::appendBundle(out, static_cast<std::uint64_t>(std::llround(deviceS * 4294967296.0)), &sensors, quaternion);
            } else {
                const auto stamp = static_cast<std::uint64_t>(std::llround(deviceS * 1e6));
                ximu3::InertialMessage inertial;
                inertial.timestampUs = stamp;
                for (int a = 0; a < 3; ++a) {
                    inertial.gyroscopeDegPerS[static_cast<std::size_t>(a)] = static_cast<float>(gyroscope[a]);
                    inertial.accelerometerG[static_cast<std::size_t>(a)] = static_cast<float>(up[a]);
                }
                ximu3::appendInertial(out, inertial, !ascii[k]);
                ximu3::appendQuaternion(out, {stamp, static_cast<float>(q.w()), static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())}, !ascii[k]);
            }
            ::sendto(sockets_[k].get(), out.data(), out.size(), 0, reinterpret_cast<const sockaddr*>(&targets_[k].address), sizeof targets_[k].address);
        }
        ++served_;
    }
}

}  // namespace rtmsk::plugins
