#include "plugins/ximu3/ximu3_protocol.hpp"

#include <charconv>
#include <cstdio>
#include <cstring>

namespace rtmsk::ximu3 {

namespace {

// Un-stuffs message[0, size) in place; the new size, or 0 on a bad escape.
std::size_t undoByteStuffing(std::uint8_t* message, std::size_t size) {
    std::size_t to = 0;
    for (std::size_t from = 0; from < size; ++from, ++to) {
        if (message[from] != kEscape) {
            message[to] = message[from];
            continue;
        }
        if (++from == size) return 0;
        if (message[from] == kEscapedEnd) message[to] = kEnd;
        else if (message[from] == kEscapedEscape) message[to] = kEscape;
        else return 0;
    }
    return to;
}

std::uint64_t readU64(const std::uint8_t* p) {
    std::uint64_t v = 0;
    for (int b = 7; b >= 0; --b) v = v << 8 | p[b];
    return v;
}
float readF32(const std::uint8_t* p) {
    const std::uint32_t bits = static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 | static_cast<std::uint32_t>(p[2]) << 16 |
                               static_cast<std::uint32_t>(p[3]) << 24;
    float v;
    std::memcpy(&v, &bits, 4);
    return v;
}

// "<letter>,<timestamp>,f,f,...\r\n" (or "\n") with exactly `count` floats.
bool parseAscii(const std::uint8_t* message, std::size_t size, std::uint64_t& timestamp, float* values, int count) {
    const char* p = reinterpret_cast<const char*>(message) + 1;
    const char* end = reinterpret_cast<const char*>(message) + size - 1;  // the '\n'
    if (end > p && end[-1] == '\r') --end;
    if (p == end || *p++ != ',') return false;
    auto [next, ec] = std::from_chars(p, end, timestamp);
    if (ec != std::errc() || next == p) return false;
    p = next;
    for (int k = 0; k < count; ++k) {
        if (p == end || *p++ != ',') return false;
        auto [after, e] = std::from_chars(p, end, values[k]);
        if (e != std::errc() || after == p) return false;
        p = after;
    }
    return p == end;
}

void writeU64(std::uint8_t* p, std::uint64_t v) {
    for (int b = 0; b < 8; ++b) p[b] = static_cast<std::uint8_t>(v >> (8 * b));
}
void writeF32(std::uint8_t* p, float v) {
    std::uint32_t bits;
    std::memcpy(&bits, &v, 4);
    for (int b = 0; b < 4; ++b) p[b] = static_cast<std::uint8_t>(bits >> (8 * b));
}

void appendStuffed(std::vector<std::uint8_t>& out, const std::uint8_t* body, std::size_t size) {
    for (std::size_t i = 0; i < size; ++i) {
        if (body[i] == kEnd) out.push_back(kEscape), out.push_back(kEscapedEnd);
        else if (body[i] == kEscape) out.push_back(kEscape), out.push_back(kEscapedEscape);
        else out.push_back(body[i]);
    }
    out.push_back(kEnd);
}

void append(std::vector<std::uint8_t>& out, std::uint8_t id, std::uint64_t timestamp, const float* values, int count, bool binary) {
    if (binary) {
        std::uint8_t body[1 + 8 + 4 * 8];
        body[0] = static_cast<std::uint8_t>(id + kBinaryIdOffset);
        writeU64(body + 1, timestamp);
        for (int k = 0; k < count; ++k) writeF32(body + 9 + 4 * k, values[k]);
        appendStuffed(out, body, static_cast<std::size_t>(9 + 4 * count));
        return;
    }
    char text[256];
    int n = std::snprintf(text, sizeof text, "%c,%llu", static_cast<char>(id), static_cast<unsigned long long>(timestamp));
    for (int k = 0; k < count; ++k) n += std::snprintf(text + n, sizeof text - static_cast<std::size_t>(n), ",%.9g", static_cast<double>(values[k]));
    n += std::snprintf(text + n, sizeof text - static_cast<std::size_t>(n), "\r\n");
    out.insert(out.end(), text, text + n);
}

}  // namespace

const char* Decoder::decodeMessage(std::uint8_t* message, std::size_t size, Message& out) {
    out.kind = Message::Kind::Other;
    if (size == 0 || message[size - 1] != kEnd) return "a message without its terminator";
    if (message[0] == '{' || message[0] == '^') return nullptr;  // a command response or a mux wrapper: not data
    size = undoByteStuffing(message, size);
    if (size == 0) return "an invalid escape sequence (0xDB not followed by 0xDC or 0xDD)";
    const std::uint8_t id = message[0];
    if (id == kQuaternionId || id == kInertialId) {
        std::uint64_t t = 0;
        float v[6];
        const int count = id == kQuaternionId ? 4 : 6;
        if (!parseAscii(message, size, t, v, count)) return id == kQuaternionId ? "an ASCII quaternion message that cannot be parsed" : "an ASCII inertial message that cannot be parsed";
        if (id == kQuaternionId) {
            out.kind = Message::Kind::Quaternion;
            out.quaternion = {t, v[0], v[1], v[2], v[3]};
        } else {
            out.kind = Message::Kind::Inertial;
            out.inertial = {t, {v[0], v[1], v[2]}, {v[3], v[4], v[5]}};
        }
        return nullptr;
    }
    if (id == kQuaternionId + kBinaryIdOffset) {
        if (size != kQuaternionBinaryBytes) return "a binary quaternion message of the wrong length";
        out.kind = Message::Kind::Quaternion;
        out.quaternion = {readU64(message + 1), readF32(message + 9), readF32(message + 13), readF32(message + 17), readF32(message + 21)};
        return nullptr;
    }
    if (id == kInertialId + kBinaryIdOffset) {
        if (size != kInertialBinaryBytes) return "a binary inertial message of the wrong length";
        out.kind = Message::Kind::Inertial;
        InertialMessage& m = out.inertial;
        m.timestampUs = readU64(message + 1);
        for (int a = 0; a < 3; ++a) {
            m.gyroscopeDegPerS[static_cast<std::size_t>(a)] = readF32(message + 9 + 4 * a);
            m.accelerometerG[static_cast<std::size_t>(a)] = readF32(message + 21 + 4 * a);
        }
        return nullptr;
    }
    return nullptr;  // another data message (magnetometer, battery, ...): not ours
}

void appendQuaternion(std::vector<std::uint8_t>& out, const QuaternionMessage& m, bool binary) {
    const float v[4] = {m.w, m.x, m.y, m.z};
    append(out, kQuaternionId, m.timestampUs, v, 4, binary);
}

void appendInertial(std::vector<std::uint8_t>& out, const InertialMessage& m, bool binary) {
    const float v[6] = {m.gyroscopeDegPerS[0], m.gyroscopeDegPerS[1], m.gyroscopeDegPerS[2], m.accelerometerG[0], m.accelerometerG[1], m.accelerometerG[2]};
    append(out, kInertialId, m.timestampUs, v, 6, binary);
}

}  // namespace rtmsk::ximu3
