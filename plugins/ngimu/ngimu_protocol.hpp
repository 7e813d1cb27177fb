#pragma once
// x-io's NGIMU over UDP: OSC 1.0 packets (one per datagram), as the NGIMU
// API (x-io's NGIMU-Software-Public, NgimuApi/Data/*.cs) reads them and the
// OSC 1.0 specification lays them out:
//   - OSC-strings are NUL-terminated and padded with NULs to 4 bytes; numbers
//     are big-endian; a message is its address ("/quaternion"), its type tags
//     (",ffff") and its arguments; a bundle is "#bundle", a 64-bit time tag
//     (seconds since the epoch, 32.32 fixed point) and elements, each a
//     32-bit size and a message or bundle.
//   - The NGIMU sends its messages in bundles whose time tag is the device's
//     clock: that is the sample's stamp. A message outside a bundle has none,
//     nor has a bundle tagged 1 (OSC's "immediately").
//   - "/quaternion": 4 floats w, x, y, z (the sensor in the device's Earth
//     frame); "/sensors": 10 floats, gyroscope xyz (deg/s), accelerometer xyz
//     (g), magnetometer xyz (uT), barometer (hPa). Other addresses: skipped.
// The decoder is ours, allocation- and exception-free for the real-time path
// (oscpack's reader throws on malformed packets); the tests check it against
// oscpack's encoder and our encoder against oscpack's reader.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

namespace rtmsk::ngimu {

constexpr int kMaxBundleDepth = 8;

struct QuaternionMessage {
    std::uint64_t timeTag = 0;  // 32.32 fixed-point seconds of the device's clock
    std::array<float, 4> q{1, 0, 0, 0};
};
struct SensorsMessage {
    std::uint64_t timeTag = 0;
    std::array<float, 3> gyroscopeDegPerS{}, accelerometerG{}, magnetometerUt{};
    float barometerHpa = 0;
};
struct Message {
    enum class Kind { Quaternion, Sensors, Other } kind = Kind::Other;
    QuaternionMessage quaternion;
    SensorsMessage sensors;
};

double calcTimeTagSeconds(std::uint64_t timeTag);

// Every message of one packet, nested bundles included: calls onMessage for
// each; nullptr when the whole packet was well formed, else why not (messages
// before the fault were delivered).
template <class OnMessage>
const char* decodePacket(const std::uint8_t* data, std::size_t size, OnMessage&& onMessage);

// Encoding, for the simulated devices and the tests: one bundle at timeTag
// with the sensors message (when given), then the quaternion message (the
// messages' own timeTag fields are not written: a message has none).
void appendBundle(std::vector<std::uint8_t>& out, std::uint64_t timeTag, const SensorsMessage* sensors, const QuaternionMessage& quaternion);

namespace detail {
// One message's content (no size prefix) at timeTag; nullptr or why it is malformed.
const char* decodeMessage(const std::uint8_t* data, std::size_t size, std::uint64_t timeTag, bool inBundle, Message& out);
std::uint32_t readU32(const std::uint8_t* p);
std::uint64_t readU64(const std::uint8_t* p);

template <class OnMessage>
const char* decodeElement(const std::uint8_t* data, std::size_t size, std::uint64_t timeTag, bool inBundle, int depth, OnMessage& onMessage) {
    static constexpr std::string_view kBundle("#bundle\0", 8);
    if (size % 4 != 0) return "an OSC element whose size is not a multiple of 4";
    if (size >= 16 && std::string_view(reinterpret_cast<const char*>(data), 8) == kBundle) {
        if (depth >= kMaxBundleDepth) return "OSC bundles nested too deep";
        const std::uint64_t tag = readU64(data + 8);
        for (std::size_t at = 16; at < size;) {
            if (size - at < 4) return "an OSC bundle element without its size";
            const std::uint32_t n = readU32(data + at);
            at += 4;
            if (n > size - at) return "an OSC bundle element longer than its bundle";
            if (const char* why = decodeElement(data + at, n, tag, true, depth + 1, onMessage)) return why;
            at += n;
        }
        return nullptr;
    }
    Message m;
    if (const char* why = decodeMessage(data, size, timeTag, inBundle, m)) return why;
    onMessage(m);
    return nullptr;
}
}  // namespace detail

template <class OnMessage>
const char* decodePacket(const std::uint8_t* data, std::size_t size, OnMessage&& onMessage) {
    return detail::decodeElement(data, size, 0, false, 0, onMessage);
}

}  // namespace rtmsk::ngimu
