#include "io/c3d_io.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>

#include "common/error.hpp"
#include "rtmsk/driver_lab.hpp"

namespace rtmsk {

namespace {

constexpr std::size_t kBlock = 512;
enum class Processor { Intel = 84, Dec = 85, Mips = 86 };

// The raw bytes of the file and how to decode numbers in them.
class Decoder {
public:
    Decoder(std::string file, std::vector<unsigned char> bytes) : file_(std::move(file)), bytes_(std::move(bytes)) {}

    void setProcessor(Processor p) { processor_ = p; }
    std::size_t size() const { return bytes_.size(); }
    const std::string& file() const { return file_; }

    void require(std::size_t offset, std::size_t count, const char* what) const {
        if (offset + count > bytes_.size())
            throw makeError(file_, 0, std::string("truncated C3D file: ") + what + " runs past the end (byte " +
                                          std::to_string(offset + count) + " of " + std::to_string(bytes_.size()) + ")");
    }
    std::uint8_t u8(std::size_t at) const { return bytes_[at]; }
    std::int8_t i8(std::size_t at) const { return static_cast<std::int8_t>(bytes_[at]); }
    std::string text(std::size_t at, std::size_t length) const {
        return std::string(reinterpret_cast<const char*>(&bytes_[at]), length);
    }
    std::uint16_t u16(std::size_t at) const {
        const unsigned a = bytes_[at], b = bytes_[at + 1];
        return static_cast<std::uint16_t>(processor_ == Processor::Mips ? (a << 8) | b : a | (b << 8));
    }
    std::int16_t i16(std::size_t at) const { return static_cast<std::int16_t>(u16(at)); }
    float f32(std::size_t at) const {
        unsigned char b[4];
        std::memcpy(b, &bytes_[at], 4);
        if (processor_ == Processor::Dec) return decodeDecFloat(b);
        if (processor_ == Processor::Mips) std::swap(b[0], b[3]), std::swap(b[1], b[2]);
        float f;
        std::memcpy(&f, b, 4);
        return f;
    }

private:
    std::string file_;
    std::vector<unsigned char> bytes_;
    Processor processor_ = Processor::Intel;
};

struct Parameter {
    int type = 0;  // -1 char, 1 byte, 2 int16, 4 float
    std::vector<int> dims;
    std::size_t dataOffset = 0;  // into the file

    std::size_t count() const {
        std::size_t n = 1;
        for (int d : dims) n *= static_cast<std::size_t>(d);
        return n;
    }
};

class Parameters {
public:
    Parameters(const Decoder& in, std::size_t sectionStart) : in_(in) {
        in.require(sectionStart, 4, "parameter section header");
        const std::size_t blocks = in.u8(sectionStart + 2);
        const std::size_t end = std::min(in.size(), sectionStart + std::max<std::size_t>(blocks, 1) * kBlock);
        std::map<int, std::string> groupNames;
        std::vector<std::pair<int, std::pair<std::string, Parameter>>> pending;
        std::size_t at = sectionStart + 4;
        while (at + 2 <= end) {
            const int nameLength = std::abs(static_cast<int>(in.i8(at)));
            const int id = in.i8(at + 1);
            if (nameLength == 0 || id == 0) break;
            in.require(at + 2, static_cast<std::size_t>(nameLength) + 2, "parameter record");
            std::string name = in.text(at + 2, static_cast<std::size_t>(nameLength));
            for (auto& c : name) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
            const std::size_t offsetField = at + 2 + static_cast<std::size_t>(nameLength);
            const int next = in.i16(offsetField);
            std::size_t body = offsetField + 2;
            if (id < 0) {
                groupNames[-id] = name;
            } else {
                in.require(body, 2, "parameter record");
                Parameter p;
                p.type = in.i8(body);
                const int numDims = in.u8(body + 1);
                in.require(body + 2, static_cast<std::size_t>(numDims), "parameter dimensions");
                for (int d = 0; d < numDims; ++d) p.dims.push_back(in.u8(body + 2 + static_cast<std::size_t>(d)));
                p.dataOffset = body + 2 + static_cast<std::size_t>(numDims);
                if (p.type != -1 && p.type != 1 && p.type != 2 && p.type != 4)
                    throw makeError(in.file(), 0, "parameter '" + name + "' has unknown data type " + std::to_string(p.type));
                in.require(p.dataOffset, p.count() * static_cast<std::size_t>(std::abs(p.type)), "parameter data");
                pending.push_back({id, {name, p}});
            }
            if (next <= 0) break;
            at = offsetField + static_cast<std::size_t>(next);
        }
        for (auto& [group, entry] : pending) {
            const auto g = groupNames.find(group);
            if (g != groupNames.end()) params_[g->second + ":" + entry.first] = entry.second;
        }
    }

    const Parameter* find(const std::string& key) const {
        const auto it = params_.find(key);
        return it == params_.end() ? nullptr : &it->second;
    }
    const Parameter& get(const std::string& key) const {
        const Parameter* p = find(key);
        if (!p) throw makeError(in_.file(), 0, "C3D parameter " + key + " is missing");
        return *p;
    }

    std::vector<double> numbers(const std::string& key) const {
        const Parameter& p = get(key);
        std::vector<double> out(p.count());
        for (std::size_t i = 0; i < out.size(); ++i) {
            switch (p.type) {
                case 1: out[i] = in_.i8(p.dataOffset + i); break;
                case 2: out[i] = in_.i16(p.dataOffset + 2 * i); break;
                case 4: out[i] = in_.f32(p.dataOffset + 4 * i); break;
                default: throw makeError(in_.file(), 0, "C3D parameter " + key + " holds text, not numbers");
            }
        }
        return out;
    }
    double number(const std::string& key, double fallback) const {
        if (!find(key)) return fallback;
        const auto v = numbers(key);
        return v.empty() ? fallback : v[0];
    }
    std::vector<std::string> strings(const std::string& key) const {
        const Parameter& p = get(key);
        if (p.type != -1) throw makeError(in_.file(), 0, "C3D parameter " + key + " is not text");
        std::vector<std::string> out;
        if (p.dims.empty()) return out;
        const std::size_t length = static_cast<std::size_t>(p.dims[0]);
        const std::size_t n = length ? p.count() / length : 0;
        for (std::size_t i = 0; i < n; ++i) {
            std::string s = in_.text(p.dataOffset + i * length, length);
            while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
            out.push_back(s);
        }
        return out;
    }
    std::string string(const std::string& key, const std::string& fallback) const {
        if (!find(key)) return fallback;
        const auto v = strings(key);
        return v.empty() ? fallback : v[0];
    }

private:
    const Decoder& in_;
    std::map<std::string, Parameter> params_;
};

std::vector<unsigned char> readBytes(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw makeError(path, 0, "cannot open C3D file");
    return std::vector<unsigned char>(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

}  // namespace

float decodeDecFloat(const unsigned char bytes[4]) {
    // VAX F-floating: 16-bit words in little-endian order but the word holding
    // sign and exponent comes first, and the hidden bit is 0.1f with exponent
    // bias 128. Swapping the words gives IEEE's bit layout worth 4x the value.
    const unsigned char ieee[4] = {bytes[2], bytes[3], bytes[0], bytes[1]};
    float f;
    std::memcpy(&f, ieee, 4);
    return f / 4.0f;
}

double C3dTrial::getPointUnitsToMetres() const {
    if (pointUnits == "mm") return 1e-3;
    if (pointUnits == "cm") return 1e-2;
    if (pointUnits == "m") return 1.0;
    throw makeError(sourceFile, 0, "unknown POINT:UNITS '" + pointUnits + "' (expected mm, cm or m)");
}

C3dPlateSample calcPlateSample(const C3dForcePlate& plate, const AnalogRow& analogRow) {
    Eigen::Vector3d force, moment;
    const auto& ch = plate.channels;
    if (plate.type == 3) {
        // Kistler: two Fx, two Fy and four Fz sensors at (+-a, +-b) from the centre.
        const double a = plate.origin.x(), b = plate.origin.y();
        const double fx12 = analogRow[ch[0]], fx34 = analogRow[ch[1]], fy14 = analogRow[ch[2]], fy23 = analogRow[ch[3]];
        const double fz1 = analogRow[ch[4]], fz2 = analogRow[ch[5]], fz3 = analogRow[ch[6]], fz4 = analogRow[ch[7]];
        force = {fx12 + fx34, fy14 + fy23, fz1 + fz2 + fz3 + fz4};
        moment = {b * (fz1 + fz2 - fz3 - fz4), a * (fz2 + fz3 - fz1 - fz4), b * (fx34 - fx12) + a * (fy14 - fy23)};
        moment += force.cross(Eigen::Vector3d(0, 0, plate.origin.z()));
    } else {
        Eigen::Matrix<double, 6, 1> raw;
        for (int k = 0; k < 6; ++k) raw[k] = analogRow[ch[static_cast<std::size_t>(k)]];
        if (plate.type == 4) raw = plate.calibration * raw;
        force = raw.head<3>();
        // ORIGIN points from the transducer to the surface centre (plate z is
        // down, so its z is negative): M_centre = M_transducer + F x origin.
        moment = raw.tail<3>() + force.cross(plate.origin);
    }
    Eigen::Vector3d cop(-moment.y() / force.z(), moment.x() / force.z(), 0.0);
    if (plate.type == 3) {
        const auto& p = plate.copCorrection;
        const double x = cop.x(), y = cop.y();
        cop.x() -= (p[0] * std::pow(y, 4) + p[1] * y * y + p[2]) * x * x * x + (p[3] * std::pow(y, 4) + p[4] * y * y + p[5]) * x;
        cop.y() -= (p[6] * std::pow(x, 4) + p[7] * x * x + p[8]) * y * y * y + (p[9] * std::pow(x, 4) + p[10] * x * x + p[11]) * y;
    }
    C3dPlateSample s;
    s.force = plate.plateToLab * force;
    s.momentAtCenter = plate.plateToLab * moment;
    s.centerOfPressure = plate.plateToLab * cop + plate.center;
    s.freeTorque = plate.plateToLab * (moment + force.cross(cop));
    return s;
}

namespace {
std::vector<C3dForcePlate> readForcePlates(const Parameters& params, const std::string& file, int numChannels) {
    std::vector<C3dForcePlate> plates;
    if (!params.find("FORCE_PLATFORM:USED")) return plates;
    const int used = static_cast<int>(params.number("FORCE_PLATFORM:USED", 0));
    if (used <= 0) return plates;
    const auto types = params.numbers("FORCE_PLATFORM:TYPE");
    const auto corners = params.numbers("FORCE_PLATFORM:CORNERS");
    const auto origins = params.numbers("FORCE_PLATFORM:ORIGIN");
    const auto channels = params.numbers("FORCE_PLATFORM:CHANNEL");
    const auto& channelDims = params.get("FORCE_PLATFORM:CHANNEL").dims;
    const std::size_t channelRows = channelDims.empty() ? 6 : static_cast<std::size_t>(channelDims[0]);
    std::vector<double> cal, copPoly;
    if (params.find("FORCE_PLATFORM:CAL_MATRIX")) cal = params.numbers("FORCE_PLATFORM:CAL_MATRIX");
    if (params.find("FORCE_PLATFORM:FPCOPPOLY")) copPoly = params.numbers("FORCE_PLATFORM:FPCOPPOLY");
    const auto fail = [&](int i, const std::string& why) {
        return makeError(file, 0, "force platform " + std::to_string(i + 1) + ": " + why);
    };
    for (int i = 0; i < used; ++i) {
        const auto u = static_cast<std::size_t>(i);
        C3dForcePlate plate;
        if (types.size() <= u) throw fail(i, "FORCE_PLATFORM:TYPE has no entry for it");
        plate.type = static_cast<int>(types[u]);
        if (plate.type != 2 && plate.type != 3 && plate.type != 4)
            throw fail(i, "type " + std::to_string(plate.type) + " is not supported (types 2, 3 and 4 are)");
        const std::size_t numPlateChannels = plate.type == 3 ? 8 : 6;
        if (corners.size() < 12 * (u + 1)) throw fail(i, "FORCE_PLATFORM:CORNERS has no entry for it");
        if (origins.size() < 3 * (u + 1)) throw fail(i, "FORCE_PLATFORM:ORIGIN has no entry for it");
        if (channelRows < numPlateChannels || channels.size() < channelRows * (u + 1))
            throw fail(i, "FORCE_PLATFORM:CHANNEL lists fewer than " + std::to_string(numPlateChannels) + " channels");
        for (std::size_t k = 0; k < 4; ++k) plate.corners[k] = {corners[12 * u + 3 * k], corners[12 * u + 3 * k + 1], corners[12 * u + 3 * k + 2]};
        if (!plugins::calcPlateFrame(plate.corners, plate.plateToLab, plate.center)) throw fail(i, "FORCE_PLATFORM:CORNERS are degenerate");
        plate.origin = {origins[3 * u], origins[3 * u + 1], origins[3 * u + 2]};
        if (plate.origin.z() > 0) plate.origin = -plate.origin;  // some writers store it positive
        for (std::size_t k = 0; k < numPlateChannels; ++k) {
            const int channel = static_cast<int>(channels[channelRows * u + k]) - 1;
            if (channel < 0 || channel >= numChannels)
                throw fail(i, "FORCE_PLATFORM:CHANNEL names analog channel " + std::to_string(channel + 1) + " of " +
                                  std::to_string(numChannels));
            plate.channels[k] = channel;
        }
        if (plate.type == 4) {
            if (cal.size() < 36 * (u + 1)) throw fail(i, "type 4 needs FORCE_PLATFORM:CAL_MATRIX");
            for (int r = 0; r < 6; ++r)
                for (int col = 0; col < 6; ++col) plate.calibration(r, col) = cal[36 * u + static_cast<std::size_t>(col * 6 + r)];
        }
        if (plate.type == 3 && copPoly.size() >= 12 * (u + 1))
            for (std::size_t k = 0; k < 12; ++k) plate.copCorrection[k] = copPoly[12 * u + k];
        plates.push_back(plate);
    }
    return plates;
}
}  // namespace

C3dTrial readC3d(const std::string& path) {
    Decoder in(path, readBytes(path));
    in.require(0, kBlock, "header");
    if (in.u8(1) != 0x50) throw makeError(path, 0, "not a C3D file (byte 2 of the header is not 0x50)");
    const std::size_t parameterStart = (static_cast<std::size_t>(std::max<int>(in.u8(0), 1)) - 1) * kBlock;
    in.require(parameterStart, 4, "parameter section");
    const int processor = in.u8(parameterStart + 3);
    if (processor != 84 && processor != 85 && processor != 86)
        throw makeError(path, 0, "unknown C3D processor type " + std::to_string(processor) + " (expected 84, 85 or 86)");
    in.setProcessor(static_cast<Processor>(processor));
    const Parameters params(in, parameterStart);

    C3dTrial trial;
    trial.sourceFile = path;
    const int numPoints = in.u16(2);
    const int analogTotal = in.u16(4);
    trial.firstFrame = in.u16(6);
    const int lastFrame = in.u16(8);
    const double scale = in.f32(12);
    const std::size_t dataStart = (static_cast<std::size_t>(std::max<int>(in.u16(16), 1)) - 1) * kBlock;
    trial.analogPerFrame = in.u16(18);
    trial.pointRate = params.number("POINT:RATE", in.f32(20));
    if (!(trial.pointRate > 0)) throw makeError(path, 0, "frame rate is not positive");
    int numFrames = lastFrame - trial.firstFrame + 1;
    // Trials longer than 65535 frames keep the true count in POINT:FRAMES.
    if (params.find("POINT:FRAMES")) {
        double frames = params.number("POINT:FRAMES", numFrames);
        if (frames < 0) frames += 65536;  // stored as a signed 16-bit word
        if (frames > numFrames) numFrames = static_cast<int>(frames);
    }
    if (numFrames <= 0) throw makeError(path, 0, "no frames (first " + std::to_string(trial.firstFrame) + ", last " +
                                                     std::to_string(lastFrame) + ")");
    const int numChannels = trial.analogPerFrame > 0 ? analogTotal / trial.analogPerFrame : 0;
    const bool floats = scale < 0;
    const double pointScale = std::abs(params.number("POINT:SCALE", scale));

    trial.pointUnits = params.string("POINT:UNITS", "m");
    if (numPoints > 0) {
        std::vector<std::string> labels = params.find("POINT:LABELS") ? params.strings("POINT:LABELS") : std::vector<std::string>{};
        for (int k = 2; static_cast<int>(labels.size()) < numPoints; ++k) {
            const std::string key = "POINT:LABELS" + std::to_string(k);
            if (!params.find(key)) break;
            for (auto& s : params.strings(key)) labels.push_back(s);
        }
        for (int m = 0; m < numPoints; ++m) {
            const auto u = static_cast<std::size_t>(m);
            trial.markerNames.push_back(u < labels.size() && !labels[u].empty() ? labels[u] : "M" + std::to_string(m + 1));
        }
    }
    std::vector<double> offsets(static_cast<std::size_t>(numChannels), 0.0), scales(static_cast<std::size_t>(numChannels), 1.0);
    double generalScale = 1.0;
    bool unsignedAnalog = false;
    if (numChannels > 0) {
        if (params.find("ANALOG:LABELS")) trial.analogLabels = params.strings("ANALOG:LABELS");
        trial.analogLabels.resize(static_cast<std::size_t>(numChannels));
        for (int c = 0; c < numChannels; ++c)
            if (trial.analogLabels[static_cast<std::size_t>(c)].empty()) trial.analogLabels[static_cast<std::size_t>(c)] = "A" + std::to_string(c + 1);
        generalScale = params.number("ANALOG:GEN_SCALE", 1.0);
        unsignedAnalog = params.string("ANALOG:FORMAT", "SIGNED") == "UNSIGNED";
        if (params.find("ANALOG:SCALE")) {
            const auto s = params.numbers("ANALOG:SCALE");
            for (std::size_t c = 0; c < s.size() && c < scales.size(); ++c) scales[c] = s[c];
        }
        if (params.find("ANALOG:OFFSET")) {
            const auto o = params.numbers("ANALOG:OFFSET");
            for (std::size_t c = 0; c < o.size() && c < offsets.size(); ++c)
                offsets[c] = unsignedAnalog && o[c] < 0 ? o[c] + 65536 : o[c];
        }
    }

    const std::size_t word = floats ? 4 : 2;
    const std::size_t frameBytes = word * (4 * static_cast<std::size_t>(numPoints) + static_cast<std::size_t>(analogTotal));
    if (frameBytes == 0) throw makeError(path, 0, "the header announces no points and no analog channels: there is nothing to read");
    const std::size_t available = in.size() > dataStart ? (in.size() - dataStart) / frameBytes : 0;
    if (available < static_cast<std::size_t>(numFrames))
        throw makeError(path, 0, "truncated C3D file: the header announces " + std::to_string(numFrames) +
                                     " frames but the data section holds " + std::to_string(available));
    const double nan = std::numeric_limits<double>::quiet_NaN();
    trial.markers.resize(numFrames, 3 * numPoints);
    trial.analog.resize(static_cast<Eigen::Index>(numFrames) * trial.analogPerFrame, numChannels);
    const auto value = [&](std::size_t at) -> double { return floats ? in.f32(at) : in.i16(at); };  // unscaled
    for (int f = 0; f < numFrames; ++f) {
        std::size_t at = dataStart + static_cast<std::size_t>(f) * frameBytes;
        for (int m = 0; m < numPoints; ++m, at += 4 * word) {
            const double x = value(at), y = value(at + word), z = value(at + 2 * word);
            const double residual = value(at + 3 * word);
            const bool missing = residual < 0 || (x == 0 && y == 0 && z == 0);
            const double s = floats ? 1.0 : pointScale;
            trial.markers(f, 3 * m) = missing ? nan : x * s;
            trial.markers(f, 3 * m + 1) = missing ? nan : y * s;
            trial.markers(f, 3 * m + 2) = missing ? nan : z * s;
        }
        for (int sub = 0; sub < trial.analogPerFrame; ++sub)
            for (int c = 0; c < numChannels; ++c, at += word) {
                const double raw = floats ? in.f32(at) : unsignedAnalog ? in.u16(at) : in.i16(at);
                const auto cu = static_cast<std::size_t>(c);
                trial.analog(static_cast<Eigen::Index>(f) * trial.analogPerFrame + sub, c) = (raw - offsets[cu]) * scales[cu] * generalScale;
            }
    }
    trial.plates = readForcePlates(params, path, numChannels);
    return trial;
}

}  // namespace rtmsk
