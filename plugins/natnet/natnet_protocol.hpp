#pragma once
// OptiTrack NatNet, the protocol Motive streams: messages of a 4-byte header
// (message id, payload size, little-endian uint16 each) over UDP; commands on
// port 1510, frames to port 1511 (multicast 239.255.42.99 by default).
// Frames (MocapFrame), server info and model definitions are decoded for
// NatNet 3.0 to 4.1; 4.1 adds a byte count after each section's count, the
// assets section and a precise time stamp.
//
// Decoding trusts nothing: every count is checked against the bytes left.
// Decoding into a reserve()d Frame allocates nothing.
#include <cstdint>
#include <string>
#include <vector>

namespace rtmsk::natnet {

enum MessageId : std::uint16_t {
    kConnect = 0, kServerInfo = 1, kRequest = 2, kResponse = 3, kRequestModelDef = 4, kModelDef = 5,
    kRequestFrameOfData = 6, kFrameOfData = 7, kMessageString = 8, kDisconnect = 9, kKeepAlive = 10,
    kUnrecognizedRequest = 100
};
inline constexpr std::uint16_t kCommandPort = 1510, kDataPort = 1511;
inline constexpr const char* kDefaultMulticastGroup = "239.255.42.99";
inline constexpr std::size_t kHeaderBytes = 4;
inline constexpr std::size_t kMaxMessageBytes = 65507;  // one UDP datagram

struct Version {
    int major = 3, minor = 0;
    bool atLeast(int M, int m) const { return major > M || (major == M && minor >= m); }
};
// "3.0", "4.1" -> Version; throws std::invalid_argument for anything else we do not speak.
Version parseVersion(const std::string& text);

struct LabeledMarker {
    std::uint32_t id = 0;  // model id << 16 | marker id
    float x = 0, y = 0, z = 0, size = 0, residual = 0;
    std::int16_t params = 0;
    std::uint16_t getModelId() const { return static_cast<std::uint16_t>(id >> 16); }
    std::uint16_t getMarkerId() const { return static_cast<std::uint16_t>(id & 0xffff); }
    bool isOccluded() const { return params & 0x01; }
    bool isPointCloudSolved() const { return params & 0x02; }
    bool isModelSolved() const { return params & 0x04; }
    bool hasModel() const { return params & 0x08; }
    bool isUnlabeled() const { return params & 0x10; }
    bool isActive() const { return params & 0x20; }
};
struct RigidBody {
    std::int32_t id = 0;
    float position[3] = {}, orientation[4] = {};  // qx, qy, qz, qw
    float meanError = 0;
    std::int16_t params = 0;
    bool isTrackingValid() const { return params & 0x01; }
};
struct Span {
    std::uint32_t first = 0, count = 0;  // into a flat array of the frame
};
struct MarkerSetData {
    char name[64] = {};
    Span markers;  // into Frame::markerSetXyz, 3 floats each
};
struct SkeletonData {
    std::int32_t id = 0;
    Span bodies;  // into Frame::skeletonBodies
};
struct AnalogData {  // a force plate or a device: channels of samples
    std::int32_t id = 0;
    Span channels;  // into Frame::channels
};
struct Frame {
    std::int32_t frameNumber = 0;
    std::vector<MarkerSetData> markerSets;
    std::vector<float> markerSetXyz, otherXyz;
    std::vector<RigidBody> rigidBodies, skeletonBodies;
    std::vector<SkeletonData> skeletons;
    std::vector<LabeledMarker> labeled;
    std::vector<AnalogData> forcePlates, devices;
    std::vector<Span> channels;     // samples of each channel, into Frame::samples
    std::vector<float> samples;
    std::uint32_t timecode = 0, timecodeSub = 0;
    double timestamp = 0;  // s
    std::uint64_t midExposureTicks = 0, dataReceivedTicks = 0, transmitTicks = 0;  // server clock ticks
    std::uint32_t precisionSeconds = 0, precisionFraction = 0;  // 4.1
    std::int16_t params = 0;
    void reserve(std::size_t markers, std::size_t bodies);
    void clear();
};
// Decodes a FrameOfData message's payload (after the 4-byte header). Returns
// nullptr or the reason it was refused.
const char* decodeFrame(const std::uint8_t* payload, std::size_t size, const Version& v, Frame& out);
// The message for a frame (header included), as Motive lays it out.
void appendFrame(std::vector<std::uint8_t>& out, const Frame& frame, const Version& v);

struct ServerInfo {
    std::string appName;
    std::uint8_t appVersion[4] = {}, natnetVersion[4] = {};
    std::uint64_t clockFrequency = 0;  // ticks per second of the frames' *Ticks stamps
    std::uint16_t dataPort = kDataPort;
    bool multicast = true;
    std::uint8_t multicastGroup[4] = {239, 255, 42, 99};
    Version getVersion() const { return {natnetVersion[0], natnetVersion[1]}; }
};
const char* decodeServerInfo(const std::uint8_t* payload, std::size_t size, ServerInfo& out);
void appendServerInfo(std::vector<std::uint8_t>& out, const ServerInfo& info);
// The client's Connect request: its name and the NatNet version it speaks.
void appendConnect(std::vector<std::uint8_t>& out, const Version& v);
void appendMessage(std::vector<std::uint8_t>& out, std::uint16_t id, const void* payload, std::size_t size);

struct MarkerSetDef {
    std::string name;
    std::vector<std::string> markers;
};
struct RigidBodyDef {
    std::string name;
    std::int32_t id = 0, parent = -1;
};
// A force plate as Motive describes it (model definition type 3, NatNet
// 2.9 on): its channels stream in the frames' force-plate data, in the order
// of `channels`.
struct ForcePlateDef {
    std::int32_t id = 0;
    std::string serial;
    float width = 0, length = 0;
    float origin[3] = {};      // from the electrical centre to the surface's centre, plate frame (C3D's ORIGIN)
    float calibration[144] = {};  // 12 x 12, for raw analog channels only
    float corners[12] = {};    // four corners in world coordinates, as C3D orders them
    std::int32_t plateType = 0, channelDataType = 0;
    std::vector<std::string> channels;  // e.g. Fx, Fy, Fz, Mx, My, Mz
};
struct ModelDefs {
    std::vector<MarkerSetDef> markerSets;
    std::vector<RigidBodyDef> rigidBodies;  // skeleton bones included
    std::vector<ForcePlateDef> forcePlates;
    std::vector<std::pair<std::string, std::int32_t>> skeletons;  // name, id
    // Labelled marker (model id, marker id) -> "marker set name" and marker name, when the definitions say.
    bool findMarker(std::uint32_t labeledId, std::string& modelName, std::string& markerName) const;
};
const char* decodeModelDefs(const std::uint8_t* payload, std::size_t size, const Version& v, ModelDefs& out);
void appendModelDefs(std::vector<std::uint8_t>& out, const ModelDefs& defs, const Version& v);

}  // namespace rtmsk::natnet
