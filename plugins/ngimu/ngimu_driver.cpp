// ngimu driver: x-io NGIMU sensors over UDP (ngimu_protocol.hpp): OSC
// bundles whose time tag stamps their /quaternion (the orientation) and
// /sensors (gyroscope, accelerometer) messages with the device's own clock.
// Everything else, the options and the time alignment included, is the UDP
// IMU driver's (plugins/imu_udp/udp_imu_driver.hpp).
#include "plugins/imu_udp/udp_imu_driver.hpp"
#include "plugins/ngimu/ngimu_protocol.hpp"

namespace {

struct Ngimu {
    static constexpr const char* kDevice = "NGIMU";
    struct Decoder {
        void reset() {}  // one OSC packet per datagram: nothing carries over
    };

    template <class OnReading, class OnError>
    static void process(Decoder&, const std::uint8_t* bytes, std::size_t size, OnReading&& onReading, OnError&& onError) {
        using rtmsk::ngimu::Message;
        const char* why = rtmsk::ngimu::decodePacket(bytes, size, [&](const Message& m) {
            rtmsk::plugins::ImuReading r;
            if (m.kind == Message::Kind::Quaternion) {
                r.kind = rtmsk::plugins::ImuReading::Kind::Orientation;
                r.deviceS = rtmsk::ngimu::calcTimeTagSeconds(m.quaternion.timeTag);
                for (std::size_t a = 0; a < 4; ++a) r.q[a] = m.quaternion.q[a];
            } else if (m.kind == Message::Kind::Sensors) {
                r.kind = rtmsk::plugins::ImuReading::Kind::Inertial;
                r.deviceS = rtmsk::ngimu::calcTimeTagSeconds(m.sensors.timeTag);
                for (std::size_t a = 0; a < 3; ++a) {
                    r.gyroscopeDegPerS[a] = m.sensors.gyroscopeDegPerS[a];
                    r.accelerometerG[a] = m.sensors.accelerometerG[a];
                }
            } else {
                return;  // other NGIMU messages (battery, euler, ...): not ours
            }
            onReading(r);
        });
        if (why) onError(why);
    }
};

}  // namespace

using NgimuDriver = rtmsk::plugins::UdpImuDriver<Ngimu>;
RTMSK_EXPORT_DRIVER(NgimuDriver, "ngimu", "1.0")
