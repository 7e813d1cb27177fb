#pragma once
// The Qualisys Track Manager real-time protocol (little-endian port, 1.20 and
// later), as its documentation defines it: 8-byte packet header (size
// including the header, type), command strings, XML parameters, and data
// frames made of components. Shared by the driver, the simulator and the
// fuzz harness; knows nothing of rtmsk's pipeline.
//
// Decoding trusts nothing: every count is checked against the bytes that
// carry it, and a frame that does not add up is refused with the reason.
// Decoding into a reserve()d Frame allocates nothing.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace rtmsk::qtm {

enum class PacketType : std::uint32_t { Error = 0, Command = 1, Xml = 2, Data = 3, NoMoreData = 4, C3dFile = 5, Event = 6, Discover = 7, QtmFile = 8 };
enum ComponentType : std::uint32_t { k3d = 1, k3dNoLabels = 2, kAnalog = 3, kForce = 4, k3dResiduals = 9, kForceSingle = 15 };

inline constexpr std::size_t kHeaderBytes = 8;
inline constexpr std::size_t kMaxPacketBytes = 1u << 24;  // far above any real frame; a larger size is a broken stream
inline constexpr std::uint16_t kDefaultPort = 22223;     // little-endian protocol
inline constexpr const char* kWelcome = "QTM RT Interface connected";

// One packet appended to `out`; a string payload is sent NUL-terminated.
void appendPacket(std::vector<std::uint8_t>& out, PacketType type, const void* payload, std::size_t size);
void appendString(std::vector<std::uint8_t>& out, PacketType type, std::string_view text);

// Reassembles packets from a TCP stream in one fixed buffer.
class PacketReader {
public:
    enum Result { Packet, Timeout, Closed, Broken };
    explicit PacketReader(std::size_t capacity = kMaxPacketBytes);
    // Waits up to timeoutNs for one whole packet. After Packet: getType(),
    // getPayload(), getPayloadSize() and getArrivalNs() describe it until the
    // next call. Broken: a size below the header or above kMaxPacketBytes (the
    // stream cannot be resynchronised; reconnect), or a packet above capacity. Closed: the peer closed or
    // the socket failed.
    Result read(int fd, std::int64_t timeoutNs);
    void reset();
    std::uint32_t getType() const { return type_; }
    const std::uint8_t* getPayload() const { return buffer_.data() + kHeaderBytes; }
    std::size_t getPayloadSize() const { return size_ - kHeaderBytes; }
    std::string_view getText() const;  // the payload as a string, without its NUL
    std::uint64_t getArrivalNs() const { return arrivalNs_; }

private:
    std::vector<std::uint8_t> buffer_;
    std::size_t have_ = 0, size_ = 0;  // bytes buffered; size of the packet delivered last (0: none)
    std::uint32_t type_ = 0;
    std::uint64_t arrivalNs_ = 0;
};

// ---- Parameters (XML) ----
struct Plate {
    int id = 0;
    std::string name;
    std::array<Eigen::Vector3d, 4> corners;  // lab frame, metres
    Eigen::Matrix3d plateToLab;              // columns: the plate's axes in the lab (C3D convention, z into the floor)
    Eigen::Vector3d center;                  // surface centre, lab frame, metres
    // What QTM also serves for a plate (the simulator writes them; the driver needs none of them):
    double frequency = 0;                    // its analog rate, Hz
    std::string type = "AMTI";               // the maker, as QTM names it
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // transducer origin, plate frame, metres
    std::vector<int> channels;               // analog channel numbers (1-based)
    Eigen::MatrixXd calibration;             // channels -> force and moment (6 x channels); empty: none
};
struct Parameters {
    double frequency = 0;              // General/Frequency: the camera rate
    std::string axisUpwards;           // The_3D/AxisUpwards, e.g. "+Z"
    std::string calibrationTime = "2026-01-01 00:00:00";  // The_3D/CalibrationTime (served; not read)
    std::vector<std::string> labels;   // The_3D labels, in the order of the 3D component
    std::vector<Plate> plates;         // Force plates, in the order of the Force component
    double forceLengthToMetres = 1e-3; // Force/Unit_Length
    bool hasGeneral = false, has3d = false, hasForce = false;
};
// Parses QTM's parameter XML (root QTM_Parameters_Ver_*), filling what it
// holds. Throws std::runtime_error naming `source` and the element at fault.
void parseParameters(const std::string& xml, Parameters& into, const std::string& source);
// The XML QTM would send for these parameters (General, The_3D, Force).
std::string makeParametersXml(const Parameters& p, const std::string& version);
// The plate's axes and centre from its corners (as C3D defines them).
void updatePlateFrame(Plate& plate);

// ---- Data frames ----
struct PlateForce {
    static constexpr std::uint32_t kMaxKept = 64;  // samples kept per frame: the driver ABI's RTMSK_MAX_PLATE_SAMPLES
    std::uint32_t id = 0;
    std::uint32_t count = 0;   // force samples this frame carried (0: none this frame)
    std::uint32_t number = 0;  // Force: order number of the first sample
    // The frame's samples, oldest first (the newest kMaxKept when it carried
    // more), each force (N), moment (N m), application point (Unit_Length) in
    // the plate's frame: samples[9 * k + v].
    std::uint32_t kept = 0;
    float samples[9 * kMaxKept] = {};
    const float* getLast() const { return samples + 9 * (kept - 1); }  // the latest sample; count > 0 only
};
struct Frame {
    std::uint64_t timestampUs = 0;
    std::uint32_t frameNumber = 0;
    bool has3d = false, hasResiduals = false, hasForce = false;
    std::uint32_t markerCount = 0;
    std::uint16_t dropRate2d = 0, outOfSyncRate2d = 0;
    std::vector<float> xyz;       // 3 per marker, mm; NaN where QTM has none
    std::vector<float> residuals; // per marker, when hasResiduals
    std::uint32_t plateCount = 0;
    std::vector<PlateForce> plates;
    void reserve(std::size_t markers, std::size_t plates);
};
// Decodes a Data packet's payload (what follows the 8-byte header). Returns
// nullptr, or the reason the frame was refused. Unknown components are skipped.
const char* decodeData(const std::uint8_t* payload, std::size_t size, Frame& out);

// A Data packet (header included) for the simulator. `xyz` has 3 floats per
// marker (NaN: missing); residuals may be null. Force samples: for each
// plate, `samplesPerPlate` samples of 9 floats; ForceSingle sends the last;
// forceToo with forceSingle sends both components (Force first), as QTM does
// when a client asks for both.
void appendDataPacket(std::vector<std::uint8_t>& out, std::uint64_t timestampUs, std::uint32_t frameNumber, const float* xyz,
                      std::uint32_t markers, const float* residuals, const float* forces, std::uint32_t plates,
                      std::uint32_t samplesPerPlate, std::uint32_t firstForceNumber, bool forceSingle, bool forceToo = false);

}  // namespace rtmsk::qtm
