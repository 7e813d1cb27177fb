#include "plugins/qualisys/qtm_protocol.hpp"

#include <sys/socket.h>
#include <tinyxml2.h>

#include <Eigen/Geometry>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "plugins/net/socket.hpp"
#include "rtmsk/driver_lab.hpp"

namespace rtmsk::qtm {

namespace {

void putU32(std::vector<std::uint8_t>& out, std::uint32_t v) {
    for (int k = 0; k < 4; ++k) out.push_back(static_cast<std::uint8_t>(v >> (8 * k)));
}
void putU16(std::vector<std::uint8_t>& out, std::uint16_t v) {
    out.push_back(static_cast<std::uint8_t>(v));
    out.push_back(static_cast<std::uint8_t>(v >> 8));
}
void putF32(std::vector<std::uint8_t>& out, float f) {
    std::uint32_t v;
    std::memcpy(&v, &f, 4);
    putU32(out, v);
}
void patchU32(std::vector<std::uint8_t>& out, std::size_t at, std::uint32_t v) {
    for (int k = 0; k < 4; ++k) out[at + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(v >> (8 * k));
}

// Bounds-checked little-endian reads over one component or packet.
struct Cursor {
    const std::uint8_t* p;
    std::size_t left;
    bool take(std::size_t n) { return n <= left; }
    std::uint32_t u32() {
        std::uint32_t v = 0;
        for (int k = 0; k < 4; ++k) v |= static_cast<std::uint32_t>(p[k]) << (8 * k);
        p += 4, left -= 4;
        return v;
    }
    std::uint16_t u16() {
        const auto v = static_cast<std::uint16_t>(p[0] | (p[1] << 8));
        p += 2, left -= 2;
        return v;
    }
    std::uint64_t u64() {
        const std::uint64_t lo = u32();
        return lo | static_cast<std::uint64_t>(u32()) << 32;
    }
    float f32() {
        const std::uint32_t v = u32();
        float f;
        std::memcpy(&f, &v, 4);
        return f;
    }
};

}  // namespace

void appendPacket(std::vector<std::uint8_t>& out, PacketType type, const void* payload, std::size_t size) {
    putU32(out, static_cast<std::uint32_t>(kHeaderBytes + size));
    putU32(out, static_cast<std::uint32_t>(type));
    const auto* b = static_cast<const std::uint8_t*>(payload);
    out.insert(out.end(), b, b + size);
}

void appendString(std::vector<std::uint8_t>& out, PacketType type, std::string_view text) {
    putU32(out, static_cast<std::uint32_t>(kHeaderBytes + text.size() + 1));
    putU32(out, static_cast<std::uint32_t>(type));
    out.insert(out.end(), text.begin(), text.end());
    out.push_back(0);
}

PacketReader::PacketReader(std::size_t capacity) : buffer_(capacity < kHeaderBytes ? kHeaderBytes : capacity) {}

void PacketReader::reset() { have_ = size_ = 0; }

std::string_view PacketReader::getText() const {
    const char* t = reinterpret_cast<const char*>(getPayload());
    std::size_t n = getPayloadSize();
    while (n > 0 && t[n - 1] == '\0') --n;
    return {t, n};
}

PacketReader::Result PacketReader::read(int fd, std::int64_t timeoutNs) {
    // Drop the packet delivered last; keep what followed it.
    if (size_ > 0) {
        std::memmove(buffer_.data(), buffer_.data() + size_, have_ - size_);
        have_ -= size_;
        size_ = 0;
    }
    const std::uint64_t deadline = net::monotonicNs() + static_cast<std::uint64_t>(timeoutNs > 0 ? timeoutNs : 0);
    for (;;) {
        if (have_ >= kHeaderBytes) {
            const std::uint32_t size = buffer_[0] | buffer_[1] << 8 | buffer_[2] << 16 | static_cast<std::uint32_t>(buffer_[3]) << 24;
            if (size < kHeaderBytes || size > buffer_.size()) return Broken;
            if (have_ >= size) {
                size_ = size;
                type_ = buffer_[4] | buffer_[5] << 8 | buffer_[6] << 16 | static_cast<std::uint32_t>(buffer_[7]) << 24;
                return Packet;
            }
        }
        const std::uint64_t now = net::monotonicNs();
        const int ready = net::waitReadable(fd, now >= deadline ? 0 : static_cast<std::int64_t>(deadline - now));
        if (ready == 0) return Timeout;
        if (ready < 0) return Closed;
        const ssize_t n = ::recv(fd, buffer_.data() + have_, buffer_.size() - have_, 0);
        if (n == 0) return Closed;
        if (n < 0) {
            if (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK) continue;
            return Closed;
        }
        have_ += static_cast<std::size_t>(n);
        arrivalNs_ = net::monotonicNs();
    }
}

// ---- Parameters ----

namespace {

[[noreturn]] void failXml(const std::string& source, const std::string& what) {
    throw std::runtime_error(source + ": QTM parameters: " + what);
}

double childNumber(const tinyxml2::XMLElement* parent, const char* name, const std::string& source, const std::string& where) {
    const tinyxml2::XMLElement* e = parent->FirstChildElement(name);
    double v = 0;
    if (!e || !e->GetText() || e->QueryDoubleText(&v) != tinyxml2::XML_SUCCESS || !std::isfinite(v))
        failXml(source, where + "/" + name + " is missing or not a finite number");
    return v;
}

double lengthUnitToMetres(const std::string& unit, const std::string& source) {
    if (unit == "mm") return 1e-3;
    if (unit == "cm") return 1e-2;
    if (unit == "m") return 1.0;
    failXml(source, "Force/Unit_Length '" + unit + "' is not mm, cm or m");
}

}  // namespace

void updatePlateFrame(Plate& plate) {
    if (!plugins::calcPlateFrame(plate.corners, plate.plateToLab, plate.center))
        throw std::runtime_error("force plate " + std::to_string(plate.id) + ": its corners are degenerate");
}

void parseParameters(const std::string& xml, Parameters& into, const std::string& source) {
    tinyxml2::XMLDocument doc;
    if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS)
        failXml(source, std::string("not well-formed XML: ") + doc.ErrorStr());
    const tinyxml2::XMLElement* root = doc.RootElement();
    if (!root || std::strncmp(root->Name(), "QTM_Parameters_Ver_", 19) != 0)
        failXml(source, std::string("the root element is <") + (root ? root->Name() : "none") + ">, not <QTM_Parameters_Ver_...>");
    if (const auto* general = root->FirstChildElement("General")) {
        into.frequency = childNumber(general, "Frequency", source, "General");
        if (!(into.frequency > 0)) failXml(source, "General/Frequency must be positive");
        into.hasGeneral = true;
    }
    if (const auto* threeD = root->FirstChildElement("The_3D")) {
        into.labels.clear();
        if (const auto* up = threeD->FirstChildElement("AxisUpwards"); up && up->GetText()) into.axisUpwards = up->GetText();
        for (const auto* label = threeD->FirstChildElement("Label"); label; label = label->NextSiblingElement("Label")) {
            const auto* name = label->FirstChildElement("Name");
            if (!name || !name->GetText() || !*name->GetText())
                failXml(source, "The_3D/Label " + std::to_string(into.labels.size() + 1) + " has no Name");
            into.labels.emplace_back(name->GetText());
        }
        if (const auto* count = threeD->FirstChildElement("Labels")) {
            int n = -1;
            if (count->QueryIntText(&n) != tinyxml2::XML_SUCCESS || n != static_cast<int>(into.labels.size()))
                failXml(source, "The_3D/Labels says " + std::string(count->GetText() ? count->GetText() : "nothing") + " but " +
                                    std::to_string(into.labels.size()) + " Label elements follow");
        }
        into.has3d = true;
    }
    if (const auto* force = root->FirstChildElement("Force")) {
        into.plates.clear();
        const auto* unit = force->FirstChildElement("Unit_Length");
        into.forceLengthToMetres = lengthUnitToMetres(unit && unit->GetText() ? unit->GetText() : "mm", source);
        if (const auto* f = force->FirstChildElement("Unit_Force"); f && f->GetText() && std::string(f->GetText()) != "N")
            failXml(source, std::string("Force/Unit_Force '") + f->GetText() + "' is not N");
        for (const auto* plate = force->FirstChildElement("Plate"); plate; plate = plate->NextSiblingElement("Plate")) {
            Plate p;
            const std::string where = "Force/Plate " + std::to_string(into.plates.size() + 1);
            // Plate_ID in the protocol's documentation; Force_Plate_Index in what QTM 2019+ sends.
            const char* idName = plate->FirstChildElement("Plate_ID") ? "Plate_ID" : "Force_Plate_Index";
            p.id = static_cast<int>(childNumber(plate, idName, source, where));
            if (const auto* n = plate->FirstChildElement("Name"); n && n->GetText()) p.name = n->GetText();
            if (plate->FirstChildElement("Frequency")) {  // the analog rate: the Force component's samples are timed by it
                p.frequency = childNumber(plate, "Frequency", source, where);
                if (!(p.frequency > 0 && p.frequency < 1e6)) failXml(source, where + "/Frequency must be a positive rate below 1 MHz");
            }
            const auto* location = plate->FirstChildElement("Location");
            if (!location) failXml(source, where + " has no Location");
            for (int k = 0; k < 4; ++k) {
                const std::string cornerName = "Corner" + std::to_string(k + 1);
                const auto* corner = location->FirstChildElement(cornerName.c_str());
                if (!corner) failXml(source, where + "/Location has no " + cornerName);
                const std::string at = where + "/Location/" + cornerName;
                p.corners[static_cast<std::size_t>(k)] = Eigen::Vector3d(childNumber(corner, "X", source, at), childNumber(corner, "Y", source, at),
                                                                         childNumber(corner, "Z", source, at)) *
                                                         into.forceLengthToMetres;
            }
            try {
                updatePlateFrame(p);
            } catch (const std::exception& e) {
                failXml(source, where + ": " + e.what());
            }
            into.plates.push_back(p);
        }
        into.hasForce = true;
    }
}

std::string makeParametersXml(const Parameters& p, const std::string& version) {
    std::string x = "<QTM_Parameters_Ver_" + version + ">\n";
    char buf[256];
    if (p.hasGeneral) {
        std::snprintf(buf, sizeof buf, "  <General>\n    <Frequency>%.6f</Frequency>\n  </General>\n", p.frequency);
        x += buf;
    }
    if (p.has3d) {
        x += "  <The_3D>\n    <AxisUpwards>" + p.axisUpwards + "</AxisUpwards>\n    <CalibrationTime>" + p.calibrationTime +
             "</CalibrationTime>\n    <Labels>" + std::to_string(p.labels.size()) + "</Labels>\n";
        for (const auto& l : p.labels)
            x += "    <Label>\n      <Name>" + l + "</Name>\n      <RGBColor>65280</RGBColor>\n      <Trajectory_Type>Measured</Trajectory_Type>\n    </Label>\n";
        x += "  </The_3D>\n";
    }
    if (p.hasForce) {
        x += "  <Force>\n    <Unit_Length>mm</Unit_Length>\n    <Unit_Force>N</Unit_Force>\n";
        // Each plate as QTM 2019+ serves it (protocol 1.25, the C++ SDK's fixtures), its elements in QTM's order.
        for (const Plate& pl : p.plates) {
            const double length = 1e3 * (pl.corners[0] - pl.corners[1]).norm(), width = 1e3 * (pl.corners[0] - pl.corners[3]).norm();
            std::snprintf(buf, sizeof buf,
                          "    <Plate>\n      <Force_Plate_Index>%d</Force_Plate_Index>\n      <Analog_Device_ID>1</Analog_Device_ID>\n"
                          "      <Frequency>%.6f</Frequency>\n",
                          pl.id, pl.frequency);
            x += buf;
            x += "      <Type>" + pl.type + "</Type>\n      <Name>" + pl.name + "</Name>\n";
            std::snprintf(buf, sizeof buf, "      <Length>%.6f</Length>\n      <Width>%.6f</Width>\n      <Location>\n", length, width);
            x += buf;
            for (int k = 0; k < 4; ++k) {
                const Eigen::Vector3d c = pl.corners[static_cast<std::size_t>(k)] * 1e3;
                std::snprintf(buf, sizeof buf, "        <Corner%d>\n          <X>%.6f</X>\n          <Y>%.6f</Y>\n          <Z>%.6f</Z>\n        </Corner%d>\n",
                              k + 1, c.x(), c.y(), c.z(), k + 1);
                x += buf;
            }
            const Eigen::Vector3d o = pl.origin * 1e3;
            std::snprintf(buf, sizeof buf, "      </Location>\n      <Origin>\n        <X>%.6f</X>\n        <Y>%.6f</Y>\n        <Z>%.6f</Z>\n      </Origin>\n",
                          o.x(), o.y(), o.z());
            x += buf;
            x += "      <Channels>\n";
            for (int ch : pl.channels)
                x += "        <Channel>\n          <Channel_No>" + std::to_string(ch) + "</Channel_No>\n          <ConversionFactor>1.000000</ConversionFactor>\n        </Channel>\n";
            x += "      </Channels>\n";
            if (pl.calibration.size() > 0) {
                x += "      <Calibration_Matrix>\n        <Rows>\n";
                for (Eigen::Index r = 0; r < pl.calibration.rows(); ++r) {
                    x += "          <Row>\n            <Columns>\n";
                    for (Eigen::Index c = 0; c < pl.calibration.cols(); ++c) {
                        std::snprintf(buf, sizeof buf, "              <Column>%.6f</Column>\n", pl.calibration(r, c));
                        x += buf;
                    }
                    x += "            </Columns>\n          </Row>\n";
                }
                x += "        </Rows>\n      </Calibration_Matrix>\n";
            }
            x += "    </Plate>\n";
        }
        x += "  </Force>\n";
    }
    return x + "</QTM_Parameters_Ver_" + version + ">\n";
}

// ---- Data ----

void Frame::reserve(std::size_t markers, std::size_t numPlates) {
    xyz.reserve(3 * markers);
    residuals.reserve(markers);
    plates.reserve(numPlates);
}

const char* decodeData(const std::uint8_t* payload, std::size_t size, Frame& out) {
    Cursor c{payload, size};
    if (!c.take(16)) return "data packet shorter than its 16-byte frame header";
    out.timestampUs = c.u64();
    out.frameNumber = c.u32();
    const std::uint32_t components = c.u32();
    out.has3d = out.hasResiduals = out.hasForce = false;
    std::uint32_t forceType = 0;
    out.markerCount = out.plateCount = 0;
    out.xyz.clear();
    out.residuals.clear();
    out.plates.clear();
    for (std::uint32_t k = 0; k < components; ++k) {
        if (!c.take(8)) return "component header beyond the end of the packet";
        Cursor head{c.p, c.left};
        const std::uint32_t componentSize = head.u32(), type = head.u32();
        if (componentSize < 8 || componentSize > c.left) return "component size beyond the end of the packet";
        Cursor body{head.p, componentSize - 8};
        c.p += componentSize, c.left -= componentSize;
        if (type == k3d || type == k3dResiduals) {
            if (out.has3d) return "two 3D components in one frame";
            if (!body.take(8)) return "3D component shorter than its header";
            const std::uint32_t n = body.u32();
            out.dropRate2d = body.u16();
            out.outOfSyncRate2d = body.u16();
            const std::size_t each = type == k3dResiduals ? 16 : 12;
            if (n > body.left / each || body.left != n * each) return "3D marker count does not match the component size";
            if (n > out.xyz.capacity() / 3 && out.xyz.capacity() > 0) return "more 3D markers than the parameters announced";
            out.has3d = true;
            out.hasResiduals = type == k3dResiduals;
            out.markerCount = n;
            for (std::uint32_t m = 0; m < n; ++m) {
                for (int a = 0; a < 3; ++a) out.xyz.push_back(body.f32());
                if (out.hasResiduals) out.residuals.push_back(body.f32());
            }
        } else if (type == kForce || type == kForceSingle) {
            // Force and ForceSingle together (a client asked for both): the Force
            // component's samples are kept, ForceSingle's latest sample is theirs.
            if (out.hasForce && type != forceType) continue;
            if (out.hasForce) return "two force components of one kind in one frame";
            forceType = type;
            // QTM sends an empty Force component (no plate count) when no plate has data.
            std::uint32_t plates = 0;
            if (body.left >= 4) plates = body.u32();
            const std::size_t minimum = type == kForceSingle ? 40 : 12;
            if (plates > body.left / minimum) return "force plate count does not match the component size";
            if (plates > out.plates.capacity() && out.plates.capacity() > 0) return "more force plates than the parameters announced";
            out.hasForce = true;
            out.plateCount = plates;
            for (std::uint32_t p = 0; p < plates; ++p) {
                PlateForce f;
                if (!body.take(type == kForceSingle ? 4 : 12)) return "force plate header beyond the end of the component";
                f.id = body.u32();
                f.count = type == kForceSingle ? 1 : body.u32();
                f.number = type == kForceSingle ? 0 : body.u32();
                if (f.count > body.left / 36) return "force sample count does not match the component size";
                for (std::uint32_t s = 0; s < f.count; ++s) {
                    float sample[9];
                    for (float& v : sample) v = body.f32();
                    if (f.count - s <= PlateForce::kMaxKept) std::copy(sample, sample + 9, f.samples + 9 * f.kept++);
                }
                out.plates.push_back(f);
            }
            if (body.left != 0) return "force component longer than its plates";
        }
        // Any other component (2D, 6D, analog, ...) is not ours: skipped by its size.
    }
    if (c.left != 0) return "data packet longer than its components";
    return nullptr;
}

void appendDataPacket(std::vector<std::uint8_t>& out, std::uint64_t timestampUs, std::uint32_t frameNumber, const float* xyz,
                      std::uint32_t markers, const float* residuals, const float* forces, std::uint32_t plates,
                      std::uint32_t samplesPerPlate, std::uint32_t firstForceNumber, bool forceSingle, bool forceToo) {
    const std::size_t start = out.size();
    putU32(out, 0);
    putU32(out, static_cast<std::uint32_t>(PacketType::Data));
    putU32(out, static_cast<std::uint32_t>(timestampUs));
    putU32(out, static_cast<std::uint32_t>(timestampUs >> 32));
    putU32(out, frameNumber);
    const bool both = forces && forceSingle && forceToo;
    putU32(out, forces ? (both ? 3 : 2) : 1);
    const std::size_t c3d = out.size();
    putU32(out, 0);
    putU32(out, residuals ? k3dResiduals : k3d);
    putU32(out, markers);
    putU16(out, 0);
    putU16(out, 0);
    for (std::uint32_t m = 0; m < markers; ++m) {
        for (int a = 0; a < 3; ++a) putF32(out, xyz[3 * m + static_cast<std::uint32_t>(a)]);
        if (residuals) putF32(out, residuals[m]);
    }
    patchU32(out, c3d, static_cast<std::uint32_t>(out.size() - c3d));
    // Force (every sample since the last frame), then ForceSingle (the latest), as asked.
    for (const bool single : {false, true}) {
        if (!forces || (single ? !forceSingle : forceSingle && !forceToo)) continue;
        const std::size_t cf = out.size();
        putU32(out, 0);
        putU32(out, single ? kForceSingle : kForce);
        putU32(out, plates);
        for (std::uint32_t p = 0; p < plates; ++p) {
            putU32(out, p + 1);
            const float* plate = forces + static_cast<std::size_t>(p) * samplesPerPlate * 9;
            if (single) {
                for (int v = 0; v < 9; ++v) putF32(out, plate[(samplesPerPlate - 1) * 9 + static_cast<std::uint32_t>(v)]);
            } else {
                putU32(out, samplesPerPlate);
                putU32(out, firstForceNumber);
                for (std::uint32_t v = 0; v < samplesPerPlate * 9; ++v) putF32(out, plate[v]);
            }
        }
        patchU32(out, cf, static_cast<std::uint32_t>(out.size() - cf));
    }
    patchU32(out, start, static_cast<std::uint32_t>(out.size() - start));
}

}  // namespace rtmsk::qtm
