#pragma once
// Wireless IMUs for tests, demos and labs without the sensors: an OpenSense
// orientation file (DataType=Quaternion .sto) served as one device per
// column, x-IMU3s (ximu3_protocol.hpp) or NGIMUs (ngimu_protocol.hpp), each
// sending to its own UDP port from its own socket, as they stream over Wi-Fi.
//
// What a real set of sensors does to a receiver, it does on purpose:
//   - each device's clock has its own origin and rate: sensor k stamps time
//     t of the file as (offset_k + t (1 + drift_k 1e-6)) s (x-IMU3: in
//     microseconds; NGIMU: as the bundle's 32.32 time tag);
//   - x-IMU3: binary or ASCII messages (per sensor, `asciiSensors`);
//   - sampling instants of its own (`phaseS`), as unsynchronised devices have;
//   - the inertial readings (gyroscope from consecutive orientations, deg/s;
//     accelerometer = gravity in the sensor frame, g; the file's world frame
//     is taken as z up, as the devices' Earth frame is) before each
//     orientation, in one datagram (x-IMU3: an Inertial message, then the
//     Quaternion message; NGIMU: one bundle of /sensors and /quaternion);
//   - dropouts: from every dropEvery-th sample of one sensor, dropRun
//     samples in a row are not sent; a missing (NaN) cell of the file is
//     never sent either.
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "io/table_io.hpp"
#include "plugins/net/socket.hpp"

namespace rtmsk::plugins {

struct ImuSimulatorOptions {
    enum class Protocol { XImu3, Ngimu } protocol = Protocol::XImu3;
    std::string host = "127.0.0.1";  // where the devices send (the PC running rtmsk)
    std::uint16_t firstPort = 9000;   // sensor k sends to firstPort + k ...
    std::vector<std::uint16_t> ports;  // ... unless its port is given here
    double speed = 1;                 // 1: the file's own rate; 0: as fast as possible
    bool loop = true;
    std::vector<double> clockOffsetS;  // per sensor; missing entries: 1000 + 37.25 k s
    std::vector<double> driftPpm;      // per sensor; missing entries: 30 (k - 3.5) ppm
    std::vector<int> asciiSensors;     // x-IMU3: these send ASCII, the others binary
    std::vector<double> phaseS;        // per sensor, from 0 to under a period: it samples (and sends) this much
                                       // after each row, the orientation slerped between the rows; missing: 0
    int dropEvery = 0;                 // 0: no dropouts
    int dropRun = 1;                   // consecutive samples lost at each dropout (at most dropEvery)
    int dropSensor = -1;
};

class ImuSimulator {
public:
    ImuSimulator(const QuaternionTable& table, const ImuSimulatorOptions& options);
    void run(const std::atomic<bool>& stop);
    // The driver option that listens to these devices: "name=port,...".
    std::string getSensorsOption() const;
    std::size_t getNumSensors() const { return table_.table.labels.size(); }
    double getRate() const { return rate_; }
    std::uint64_t getSamplesServed() const { return served_.load(); }  // rows sent (whole laps included)
    // Sensor k's clock at time t of the file (s since its first row).
    double calcDeviceSeconds(std::size_t sensor, double t) const;
    bool isDropped(std::size_t sensor, std::uint64_t sample) const;

private:
    const QuaternionTable& table_;
    ImuSimulatorOptions options_;
    double rate_ = 100, lapSeconds_ = 0;
    std::vector<net::Fd> sockets_;
    std::vector<net::Endpoint> targets_;
    std::vector<std::uint16_t> ports_;
    std::atomic<std::uint64_t> served_{0};
};

}  // namespace rtmsk::plugins
