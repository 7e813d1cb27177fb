#pragma once
// x-io's x-IMU3 data messages, as the device sends them over UDP (and every
// other transport): what rtmsk decodes and what its simulated device sends.
//
// Learned from x-io's open x-IMU3 API (x-IMU3-Software, Rust: decoder.rs,
// data_message.rs, the generated *_message.rs), written here from that
// description:
//   - Every message ends in '\n' (0x0A). One starting '{' is a JSON command
//     or response, '^' a mux wrapper; anything else is a data message.
//   - A data message is ASCII or binary. ASCII: the message's letter, then
//     comma-separated fields, "\r\n": "Q,<timestamp us>,w,x,y,z". Binary:
//     the letter + 0x80, then the fields packed little-endian with no padding
//     (timestamp u64 in microseconds of the device's clock, then f32s), then
//     the terminator; its length is checked exactly.
//   - Binary messages are byte-stuffed (SLIP's bytes): inside the message
//     0x0A is sent as 0xDB 0xDC and 0xDB as 0xDB 0xDD; any other byte after
//     0xDB is an error.
//   - A message longer than the vendor decoder's 4096-byte buffer is an
//     overrun: dropped, and decoding starts afresh.
// Decoded here: Quaternion ('Q': w, x, y, z, the sensor frame in the Earth
// frame of the device's AHRS, R_ES) and Inertial ('I': gyroscope deg/s,
// accelerometer g, both in the sensor frame). Other messages are counted and
// skipped. The decoder allocates nothing.
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace rtmsk::ximu3 {

constexpr std::uint8_t kEnd = 0x0A, kEscape = 0xDB, kEscapedEnd = 0xDC, kEscapedEscape = 0xDD;
constexpr std::size_t kMaxMessageBytes = 4096;
constexpr std::uint8_t kQuaternionId = 'Q', kInertialId = 'I', kBinaryIdOffset = 0x80;
constexpr std::size_t kQuaternionBinaryBytes = 1 + 8 + 4 * 4 + 1, kInertialBinaryBytes = 1 + 8 + 6 * 4 + 1;

struct QuaternionMessage {
    std::uint64_t timestampUs = 0;
    float w = 1, x = 0, y = 0, z = 0;
};

struct InertialMessage {
    std::uint64_t timestampUs = 0;
    std::array<float, 3> gyroscopeDegPerS{};  // sensor frame
    std::array<float, 3> accelerometerG{};    // sensor frame, gravity included (specific force)
};

struct Message {
    enum class Kind { Quaternion, Inertial, Other } kind = Kind::Other;
    QuaternionMessage quaternion;
    InertialMessage inertial;
};

// One stream's decoder: bytes in, messages out, across datagram boundaries
// (the vendor's decoder keeps its buffer from one read to the next too).
class Decoder {
public:
    // Calls onMessage(const Message&) for each message decoded and
    // onError(const char* why) for each refused; an Other message (commands,
    // other data) goes to onMessage with Kind::Other.
    template <class OnMessage, class OnError>
    void process(const std::uint8_t* bytes, std::size_t size, OnMessage&& onMessage, OnError&& onError) {
        for (std::size_t i = 0; i < size; ++i) {
            if (index_ == buffer_.size()) {
                onError("a message overran the 4096-byte buffer (no terminator)");
                index_ = 0;
                overrun_ = true;
            }
            buffer_[index_++] = bytes[i];
            if (bytes[i] != kEnd) continue;
            // The tail of an overrun message is not a message of its own.
            if (overrun_) {
                overrun_ = false;
                index_ = 0;
                continue;
            }
            Message m;
            if (const char* why = decodeMessage(buffer_.data(), index_, m)) onError(why);
            else onMessage(m);
            index_ = 0;
        }
    }
    void reset() { index_ = 0, overrun_ = false; }

    // One whole message, terminator included; un-stuffs it in place. nullptr
    // when decoded, or why it was refused.
    static const char* decodeMessage(std::uint8_t* message, std::size_t size, Message& out);

private:
    std::array<std::uint8_t, kMaxMessageBytes> buffer_{};
    std::size_t index_ = 0;
    bool overrun_ = false;
};

// Encoding, for the simulated device and the tests: appends one message.
void appendQuaternion(std::vector<std::uint8_t>& out, const QuaternionMessage& m, bool binary);
void appendInertial(std::vector<std::uint8_t>& out, const InertialMessage& m, bool binary);

}  // namespace rtmsk::ximu3
