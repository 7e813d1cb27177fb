#include "plugins/ngimu/ngimu_protocol.hpp"

#include <cstring>
#include <string>

namespace rtmsk::ngimu {

double calcTimeTagSeconds(std::uint64_t timeTag) {
    return static_cast<double>(timeTag >> 32) + static_cast<double>(timeTag & 0xFFFFFFFFu) / 4294967296.0;
}

namespace detail {

std::uint32_t readU32(const std::uint8_t* p) {
    return static_cast<std::uint32_t>(p[0]) << 24 | static_cast<std::uint32_t>(p[1]) << 16 | static_cast<std::uint32_t>(p[2]) << 8 | p[3];
}
std::uint64_t readU64(const std::uint8_t* p) { return static_cast<std::uint64_t>(readU32(p)) << 32 | readU32(p + 4); }

namespace {
float readF32(const std::uint8_t* p) {
    const std::uint32_t bits = readU32(p);
    float v;
    std::memcpy(&v, &bits, 4);
    return v;
}
// An OSC-string at data[at, size): its text, and `at` moved past its padding; false if unterminated.
bool readString(const std::uint8_t* data, std::size_t size, std::size_t& at, std::string_view& text) {
    const void* nul = std::memchr(data + at, 0, size - at);
    if (!nul) return false;
    const std::size_t length = static_cast<std::size_t>(static_cast<const std::uint8_t*>(nul) - (data + at));
    text = std::string_view(reinterpret_cast<const char*>(data + at), length);
    at += (length + 4) / 4 * 4;
    return at <= size;
}
}  // namespace

const char* decodeMessage(const std::uint8_t* data, std::size_t size, std::uint64_t timeTag, bool inBundle, Message& out) {
    out.kind = Message::Kind::Other;
    std::size_t at = 0;
    std::string_view address, tags;
    if (size == 0 || data[0] != '/') return "an OSC message whose address does not start with '/'";
    if (!readString(data, size, at, address)) return "an OSC message whose address is not terminated";
    if (at == size) return nullptr;  // no type tags: an OSC 1.0 message without arguments
    if (!readString(data, size, at, tags) || tags.empty() || tags[0] != ',') return "an OSC message without its type tags";
    tags.remove_prefix(1);
    const bool quaternion = address == "/quaternion", sensors = address == "/sensors";
    if (!quaternion && !sensors) return nullptr;
    const std::size_t count = quaternion ? 4 : 10;
    if (tags != std::string_view("ffffffffff", count)) return quaternion ? "an NGIMU /quaternion message not of 4 floats" : "an NGIMU /sensors message not of 10 floats";
    if (size - at != 4 * count) return "an OSC message whose arguments do not fill it";
    if (!inBundle) return "an NGIMU message outside a bundle (no time tag to stamp it)";
    if (timeTag == 1) return "an NGIMU bundle time-tagged 'immediately' (1), not with the device's clock";
    float v[10];
    for (std::size_t k = 0; k < count; ++k) v[k] = readF32(data + at + 4 * k);
    if (quaternion) {
        out.kind = Message::Kind::Quaternion;
        out.quaternion = {timeTag, {v[0], v[1], v[2], v[3]}};
    } else {
        out.kind = Message::Kind::Sensors;
        out.sensors = {timeTag, {v[0], v[1], v[2]}, {v[3], v[4], v[5]}, {v[6], v[7], v[8]}, v[9]};
    }
    return nullptr;
}

}  // namespace detail

namespace {
void putU32(std::vector<std::uint8_t>& out, std::uint32_t v) {
    for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<std::uint8_t>(v >> s));
}
void putString(std::vector<std::uint8_t>& out, std::string_view text) {
    out.insert(out.end(), text.begin(), text.end());
    out.resize(out.size() + 4 - text.size() % 4, 0);  // the NUL and the padding
}
void putMessage(std::vector<std::uint8_t>& out, std::string_view address, const float* values, std::size_t count) {
    const std::size_t sizeAt = out.size();
    putU32(out, 0);
    putString(out, address);
    putString(out, std::string(",") + std::string(count, 'f'));
    for (std::size_t k = 0; k < count; ++k) {
        std::uint32_t bits;
        std::memcpy(&bits, &values[k], 4);
        putU32(out, bits);
    }
    const auto size = static_cast<std::uint32_t>(out.size() - sizeAt - 4);
    for (int b = 0; b < 4; ++b) out[sizeAt + static_cast<std::size_t>(b)] = static_cast<std::uint8_t>(size >> (24 - 8 * b));
}
}  // namespace

void appendBundle(std::vector<std::uint8_t>& out, std::uint64_t timeTag, const SensorsMessage* sensors, const QuaternionMessage& quaternion) {
    putString(out, "#bundle");
    putU32(out, static_cast<std::uint32_t>(timeTag >> 32));
    putU32(out, static_cast<std::uint32_t>(timeTag));
    if (sensors) {
        const SensorsMessage& m = *sensors;
        const float s[10] = {m.gyroscopeDegPerS[0], m.gyroscopeDegPerS[1], m.gyroscopeDegPerS[2], m.accelerometerG[0], m.accelerometerG[1],
                             m.accelerometerG[2],   m.magnetometerUt[0],   m.magnetometerUt[1],   m.magnetometerUt[2], m.barometerHpa};
        putMessage(out, "/sensors", s, 10);
    }
    putMessage(out, "/quaternion", quaternion.q.data(), 4);
}

}  // namespace rtmsk::ngimu
