// ximu3 driver: x-io x-IMU3 sensors over UDP (ximu3_protocol.hpp), ASCII and
// binary messages mixed freely: Quaternion messages are the orientations,
// Inertial messages the angular velocities and accelerations. Device stamps
// are microseconds of each device's own clock. Everything else, the options
// and the time alignment included, is the UDP IMU driver's
// (plugins/imu_udp/udp_imu_driver.hpp).
#include "plugins/imu_udp/udp_imu_driver.hpp"
#include "plugins/ximu3/ximu3_protocol.hpp"

namespace {

struct XImu3 {
    static constexpr const char* kDevice = "x-IMU3";
    using Decoder = rtmsk::ximu3::Decoder;

    template <class OnReading, class OnError>
    static void process(Decoder& decoder, const std::uint8_t* bytes, std::size_t size, OnReading&& onReading, OnError&& onError) {
        using rtmsk::ximu3::Message;
        decoder.process(
            bytes, size,
            [&](const Message& m) {
                rtmsk::plugins::ImuReading r;
                if (m.kind == Message::Kind::Quaternion) {
                    r.kind = rtmsk::plugins::ImuReading::Kind::Orientation;
                    r.deviceS = static_cast<double>(m.quaternion.timestampUs) * 1e-6;
                    r.q = {m.quaternion.w, m.quaternion.x, m.quaternion.y, m.quaternion.z};
                } else if (m.kind == Message::Kind::Inertial) {
                    r.kind = rtmsk::plugins::ImuReading::Kind::Inertial;
                    r.deviceS = static_cast<double>(m.inertial.timestampUs) * 1e-6;
                    for (std::size_t a = 0; a < 3; ++a) {
                        r.gyroscopeDegPerS[a] = m.inertial.gyroscopeDegPerS[a];
                        r.accelerometerG[a] = m.inertial.accelerometerG[a];
                    }
                } else {
                    return;  // commands, other data: not ours
                }
                onReading(r);
            },
            onError);
    }
};

}  // namespace

using XImu3Driver = rtmsk::plugins::UdpImuDriver<XImu3>;
RTMSK_EXPORT_DRIVER(XImu3Driver, "ximu3", "1.0")
