#include "plugins/natnet/natnet_protocol.hpp"

#include <cmath>
#include <cstring>
#include <stdexcept>

namespace rtmsk::natnet {

namespace {

struct Reader {
    const std::uint8_t* p;
    std::size_t left;
    bool ok = true;
    bool need(std::size_t n) {
        if (n > left) ok = false;
        return ok;
    }
    template <class T>
    T get() {
        T v{};
        if (!need(sizeof v)) return v;
        std::memcpy(&v, p, sizeof v);  // little-endian on every host we build for
        p += sizeof v, left -= sizeof v;
        return v;
    }
    void getFloats(float* out, int n) {
        for (int k = 0; k < n; ++k) out[k] = get<float>();
    }
    // A count, checked against the bytes it needs at the least.
    std::uint32_t getCount(std::size_t minBytesEach) {
        const auto n = get<std::int32_t>();
        if (n < 0 || (minBytesEach > 0 && static_cast<std::size_t>(n) > left / minBytesEach)) ok = false;
        return ok ? static_cast<std::uint32_t>(n) : 0;
    }
    // A NUL-terminated string; into `out` (cut to its size) when given.
    void getString(char* out, std::size_t outSize) {
        const void* end = std::memchr(p, 0, left);
        if (!end) {
            ok = false;
            return;
        }
        const std::size_t n = static_cast<std::size_t>(static_cast<const std::uint8_t*>(end) - p);
        if (out && outSize) {
            const std::size_t k = n < outSize - 1 ? n : outSize - 1;
            std::memcpy(out, p, k);
            out[k] = 0;
        }
        p += n + 1, left -= n + 1;
    }
    std::string getString() {
        const void* end = std::memchr(p, 0, left);
        if (!end) {
            ok = false;
            return {};
        }
        std::string s(reinterpret_cast<const char*>(p), static_cast<const std::uint8_t*>(end) - p);
        p += s.size() + 1, left -= s.size() + 1;
        return s;
    }
    void skip(std::size_t n) {
        if (need(n)) p += n, left -= n;
    }
};

struct Writer {
    std::vector<std::uint8_t>& out;
    template <class T>
    void put(T v) {
        const auto* b = reinterpret_cast<const std::uint8_t*>(&v);
        out.insert(out.end(), b, b + sizeof v);
    }
    void putString(const std::string& s) {
        out.insert(out.end(), s.begin(), s.end());
        out.push_back(0);
    }
    // 4.1: a byte count after each count; returns where to patch it.
    std::size_t sizeSlot(const Version& v) {
        if (!v.atLeast(4, 1)) return 0;
        const std::size_t at = out.size();
        put<std::int32_t>(0);
        return at;
    }
    void patchSize(std::size_t at, const Version& v) {
        if (!v.atLeast(4, 1)) return;
        const auto n = static_cast<std::int32_t>(out.size() - at - 4);
        std::memcpy(&out[at], &n, 4);
    }
};

void readRigidBody(Reader& r, RigidBody& b) {
    b.id = r.get<std::int32_t>();
    r.getFloats(b.position, 3);
    r.getFloats(b.orientation, 4);
    b.meanError = r.get<float>();
    b.params = r.get<std::int16_t>();
}
void writeRigidBody(Writer& w, const RigidBody& b) {
    w.put(b.id);
    for (float f : b.position) w.put(f);
    for (float f : b.orientation) w.put(f);
    w.put(b.meanError);
    w.put(b.params);
}
constexpr std::size_t kRigidBodyBytes = 4 + 28 + 4 + 2;
constexpr std::size_t kLabeledBytes = 4 + 12 + 4 + 2 + 4;

// The 4.1 byte count of a section: read, and checked against what remains.
bool readSectionSize(Reader& r, const Version& v) {
    if (!v.atLeast(4, 1)) return true;
    const auto n = r.get<std::int32_t>();
    if (n < 0 || static_cast<std::size_t>(n) > r.left) r.ok = false;
    return r.ok;
}

void readAnalog(Reader& r, const Version& v, std::vector<AnalogData>& into, Frame& f) {
    const std::uint32_t n = r.getCount(8);
    if (!readSectionSize(r, v)) return;
    for (std::uint32_t k = 0; k < n && r.ok; ++k) {
        AnalogData a;
        a.id = r.get<std::int32_t>();
        const std::uint32_t channels = r.getCount(4);
        a.channels = {static_cast<std::uint32_t>(f.channels.size()), channels};
        for (std::uint32_t c = 0; c < channels && r.ok; ++c) {
            const std::uint32_t samples = r.getCount(4);
            f.channels.push_back({static_cast<std::uint32_t>(f.samples.size()), samples});
            for (std::uint32_t s = 0; s < samples && r.ok; ++s) f.samples.push_back(r.get<float>());
        }
        into.push_back(a);
    }
}
void writeAnalog(Writer& w, const Version& v, const std::vector<AnalogData>& list, const Frame& f) {
    w.put(static_cast<std::int32_t>(list.size()));
    const std::size_t slot = w.sizeSlot(v);
    for (const AnalogData& a : list) {
        w.put(a.id);
        w.put(static_cast<std::int32_t>(a.channels.count));
        for (std::uint32_t c = 0; c < a.channels.count; ++c) {
            const Span& ch = f.channels[a.channels.first + c];
            w.put(static_cast<std::int32_t>(ch.count));
            for (std::uint32_t s = 0; s < ch.count; ++s) w.put(f.samples[ch.first + s]);
        }
    }
    w.patchSize(slot, v);
}

}  // namespace

Version parseVersion(const std::string& text) {
    if (text == "3.0") return {3, 0};
    if (text == "3.1") return {3, 1};
    if (text == "4.0") return {4, 0};
    if (text == "4.1") return {4, 1};
    throw std::invalid_argument("NatNet version '" + text + "': expected 3.0, 3.1, 4.0 or 4.1");
}

void Frame::reserve(std::size_t markers, std::size_t bodies) {
    markerSets.reserve(16);
    markerSetXyz.reserve(3 * markers);
    otherXyz.reserve(3 * markers);
    labeled.reserve(markers);
    rigidBodies.reserve(bodies);
    skeletonBodies.reserve(bodies);
    skeletons.reserve(16);
    forcePlates.reserve(16);
    devices.reserve(16);
    channels.reserve(256);
    samples.reserve(4096);
}

void Frame::clear() {
    markerSets.clear();
    markerSetXyz.clear();
    otherXyz.clear();
    rigidBodies.clear();
    skeletonBodies.clear();
    skeletons.clear();
    labeled.clear();
    forcePlates.clear();
    devices.clear();
    channels.clear();
    samples.clear();
}

const char* decodeFrame(const std::uint8_t* payload, std::size_t size, const Version& v, Frame& f) {
    if (!v.atLeast(3, 0)) return "NatNet before 3.0 is not supported";
    f.clear();
    Reader r{payload, size};
    f.frameNumber = r.get<std::int32_t>();
    // Marker sets: name, then its markers.
    const std::uint32_t sets = r.getCount(5);
    if (!readSectionSize(r, v)) return "marker set section size beyond the message";
    for (std::uint32_t k = 0; k < sets && r.ok; ++k) {
        MarkerSetData m;
        r.getString(m.name, sizeof m.name);
        const std::uint32_t n = r.getCount(12);
        m.markers = {static_cast<std::uint32_t>(f.markerSetXyz.size() / 3), n};
        for (std::uint32_t j = 0; j < 3 * n && r.ok; ++j) f.markerSetXyz.push_back(r.get<float>());
        f.markerSets.push_back(m);
    }
    if (!r.ok) return "marker sets do not fit the message";
    const std::uint32_t others = r.getCount(12);
    if (!readSectionSize(r, v)) return "other markers section size beyond the message";
    for (std::uint32_t j = 0; j < 3 * others && r.ok; ++j) f.otherXyz.push_back(r.get<float>());
    if (!r.ok) return "other markers do not fit the message";
    const std::uint32_t bodies = r.getCount(kRigidBodyBytes);
    if (!readSectionSize(r, v)) return "rigid body section size beyond the message";
    for (std::uint32_t k = 0; k < bodies && r.ok; ++k) {
        RigidBody b;
        readRigidBody(r, b);
        f.rigidBodies.push_back(b);
    }
    if (!r.ok) return "rigid bodies do not fit the message";
    const std::uint32_t skeletons = r.getCount(8);
    if (!readSectionSize(r, v)) return "skeleton section size beyond the message";
    for (std::uint32_t k = 0; k < skeletons && r.ok; ++k) {
        SkeletonData s;
        s.id = r.get<std::int32_t>();
        const std::uint32_t n = r.getCount(kRigidBodyBytes);
        s.bodies = {static_cast<std::uint32_t>(f.skeletonBodies.size()), n};
        for (std::uint32_t j = 0; j < n && r.ok; ++j) {
            RigidBody b;
            readRigidBody(r, b);
            f.skeletonBodies.push_back(b);
        }
        f.skeletons.push_back(s);
    }
    if (!r.ok) return "skeletons do not fit the message";
    if (v.atLeast(4, 1)) {  // assets: not ours, skipped by their byte count
        r.getCount(0);
        const auto n = r.get<std::int32_t>();
        if (n < 0) return "asset section size is negative";
        r.skip(static_cast<std::size_t>(n));
        if (!r.ok) return "asset section size beyond the message";
    }
    const std::uint32_t labeled = r.getCount(kLabeledBytes);
    if (!readSectionSize(r, v)) return "labeled marker section size beyond the message";
    for (std::uint32_t k = 0; k < labeled && r.ok; ++k) {
        LabeledMarker m;
        m.id = r.get<std::uint32_t>();
        m.x = r.get<float>(), m.y = r.get<float>(), m.z = r.get<float>();
        m.size = r.get<float>();
        m.params = r.get<std::int16_t>();
        m.residual = r.get<float>();
        f.labeled.push_back(m);
    }
    if (!r.ok) return "labeled markers do not fit the message";
    readAnalog(r, v, f.forcePlates, f);
    if (!r.ok) return "force plates do not fit the message";
    readAnalog(r, v, f.devices, f);
    if (!r.ok) return "devices do not fit the message";
    f.timecode = r.get<std::uint32_t>();
    f.timecodeSub = r.get<std::uint32_t>();
    f.timestamp = r.get<double>();
    f.midExposureTicks = r.get<std::uint64_t>();
    f.dataReceivedTicks = r.get<std::uint64_t>();
    f.transmitTicks = r.get<std::uint64_t>();
    if (v.atLeast(4, 1)) {
        f.precisionSeconds = r.get<std::uint32_t>();
        f.precisionFraction = r.get<std::uint32_t>();
    }
    f.params = r.get<std::int16_t>();
    r.get<std::int32_t>();  // end of data
    if (!r.ok) return "frame suffix (time stamps) beyond the message";
    return nullptr;
}

void appendMessage(std::vector<std::uint8_t>& out, std::uint16_t id, const void* payload, std::size_t size) {
    Writer w{out};
    w.put(id);
    w.put(static_cast<std::uint16_t>(size));
    const auto* b = static_cast<const std::uint8_t*>(payload);
    out.insert(out.end(), b, b + size);
}

void appendFrame(std::vector<std::uint8_t>& out, const Frame& f, const Version& v) {
    const std::size_t start = out.size();
    Writer w{out};
    w.put<std::uint16_t>(kFrameOfData);
    w.put<std::uint16_t>(0);
    w.put(f.frameNumber);
    w.put(static_cast<std::int32_t>(f.markerSets.size()));
    std::size_t slot = w.sizeSlot(v);
    for (const MarkerSetData& m : f.markerSets) {
        w.putString(m.name);
        w.put(static_cast<std::int32_t>(m.markers.count));
        for (std::uint32_t j = 0; j < 3 * m.markers.count; ++j) w.put(f.markerSetXyz[3 * m.markers.first + j]);
    }
    w.patchSize(slot, v);
    w.put(static_cast<std::int32_t>(f.otherXyz.size() / 3));
    slot = w.sizeSlot(v);
    for (float x : f.otherXyz) w.put(x);
    w.patchSize(slot, v);
    w.put(static_cast<std::int32_t>(f.rigidBodies.size()));
    slot = w.sizeSlot(v);
    for (const RigidBody& b : f.rigidBodies) writeRigidBody(w, b);
    w.patchSize(slot, v);
    w.put(static_cast<std::int32_t>(f.skeletons.size()));
    slot = w.sizeSlot(v);
    for (const SkeletonData& s : f.skeletons) {
        w.put(s.id);
        w.put(static_cast<std::int32_t>(s.bodies.count));
        for (std::uint32_t j = 0; j < s.bodies.count; ++j) writeRigidBody(w, f.skeletonBodies[s.bodies.first + j]);
    }
    w.patchSize(slot, v);
    if (v.atLeast(4, 1)) {
        w.put<std::int32_t>(0);  // no assets
        w.put<std::int32_t>(0);
    }
    w.put(static_cast<std::int32_t>(f.labeled.size()));
    slot = w.sizeSlot(v);
    for (const LabeledMarker& m : f.labeled) {
        w.put(m.id);
        w.put(m.x), w.put(m.y), w.put(m.z);
        w.put(m.size);
        w.put(m.params);
        w.put(m.residual);
    }
    w.patchSize(slot, v);
    writeAnalog(w, v, f.forcePlates, f);
    writeAnalog(w, v, f.devices, f);
    w.put(f.timecode);
    w.put(f.timecodeSub);
    w.put(f.timestamp);
    w.put(f.midExposureTicks);
    w.put(f.dataReceivedTicks);
    w.put(f.transmitTicks);
    if (v.atLeast(4, 1)) {
        w.put(f.precisionSeconds);
        w.put(f.precisionFraction);
    }
    w.put(f.params);
    w.put<std::int32_t>(0);
    const auto n = static_cast<std::uint16_t>(out.size() - start - kHeaderBytes);
    std::memcpy(&out[start + 2], &n, 2);
}

const char* decodeServerInfo(const std::uint8_t* payload, std::size_t size, ServerInfo& out) {
    if (size < 256 + 8) return "server info shorter than its name and versions";
    const void* end = std::memchr(payload, 0, 256);
    out.appName.assign(reinterpret_cast<const char*>(payload), end ? static_cast<const std::uint8_t*>(end) - payload : 256);
    std::memcpy(out.appVersion, payload + 256, 4);
    std::memcpy(out.natnetVersion, payload + 260, 4);
    Reader r{payload + 264, size - 264};
    if (r.left >= 15) {  // NatNet 3.0 and later: the clock and where the frames go
        out.clockFrequency = r.get<std::uint64_t>();
        out.dataPort = r.get<std::uint16_t>();
        out.multicast = r.get<std::uint8_t>() != 0;
        for (auto& b : out.multicastGroup) b = r.get<std::uint8_t>();
    }
    return nullptr;
}

void appendServerInfo(std::vector<std::uint8_t>& out, const ServerInfo& info) {
    std::vector<std::uint8_t> p(256, 0);
    std::memcpy(p.data(), info.appName.data(), info.appName.size() < 255 ? info.appName.size() : 255);
    p.insert(p.end(), info.appVersion, info.appVersion + 4);
    p.insert(p.end(), info.natnetVersion, info.natnetVersion + 4);
    Writer w{p};
    w.put(info.clockFrequency);
    w.put(info.dataPort);
    w.put<std::uint8_t>(info.multicast ? 1 : 0);
    for (auto b : info.multicastGroup) w.put(b);
    appendMessage(out, kServerInfo, p.data(), p.size());
}

void appendConnect(std::vector<std::uint8_t>& out, const Version& v) {
    std::vector<std::uint8_t> p(256, 0);
    std::memcpy(p.data(), "rtmsk", 5);
    const std::uint8_t version[4] = {static_cast<std::uint8_t>(v.major), static_cast<std::uint8_t>(v.minor), 0, 0};
    p.insert(p.end(), version, version + 4);
    p.insert(p.end(), version, version + 4);
    appendMessage(out, kConnect, p.data(), p.size());
}

namespace {
// A rigid body's description: name, ids, offset; 3.0+ its markers; 4.0+ their names.
bool readRigidBodyDef(Reader& r, const Version& v, RigidBodyDef& d) {
    d.name = r.getString();
    d.id = r.get<std::int32_t>();
    d.parent = r.get<std::int32_t>();
    r.skip(12);
    const std::uint32_t markers = r.getCount(16);
    r.skip(16 * static_cast<std::size_t>(markers));
    if (v.atLeast(4, 0))
        for (std::uint32_t k = 0; k < markers && r.ok; ++k) r.getString(nullptr, 0);
    return r.ok;
}
void writeRigidBodyDef(Writer& w, const RigidBodyDef& d) {
    w.putString(d.name);
    w.put(d.id);
    w.put(d.parent);
    for (int k = 0; k < 3; ++k) w.put(0.0f);
    w.put<std::int32_t>(0);  // no marker list: names come from the marker sets
}
}  // namespace

const char* decodeModelDefs(const std::uint8_t* payload, std::size_t size, const Version& v, ModelDefs& out) {
    out = {};
    Reader r{payload, size};
    const std::uint32_t n = r.getCount(4);
    for (std::uint32_t k = 0; k < n && r.ok; ++k) {
        const auto type = r.get<std::int32_t>();
        std::size_t end = 0;
        if (v.atLeast(4, 1)) {
            const auto bytes = r.get<std::int32_t>();
            if (bytes < 0 || static_cast<std::size_t>(bytes) > r.left) return "a model definition's size is beyond the message";
            end = r.left - static_cast<std::size_t>(bytes);  // what is left once it is read
        }
        if (type == 0) {
            MarkerSetDef m;
            m.name = r.getString();
            const std::uint32_t markers = r.getCount(1);
            for (std::uint32_t j = 0; j < markers && r.ok; ++j) m.markers.push_back(r.getString());
            out.markerSets.push_back(m);
        } else if (type == 1) {
            RigidBodyDef d;
            if (readRigidBodyDef(r, v, d)) out.rigidBodies.push_back(d);
        } else if (type == 2) {
            std::string name = r.getString();
            const auto id = r.get<std::int32_t>();
            out.skeletons.emplace_back(name, id);
            const std::uint32_t bones = r.getCount(8);
            for (std::uint32_t j = 0; j < bones && r.ok; ++j) {
                RigidBodyDef d;
                if (readRigidBodyDef(r, v, d)) out.rigidBodies.push_back(d);
            }
        } else if (type == 3) {
            ForcePlateDef d;
            d.id = r.get<std::int32_t>();
            d.serial = r.getString();
            d.width = r.get<float>();
            d.length = r.get<float>();
            r.getFloats(d.origin, 3);
            r.getFloats(d.calibration, 144);
            r.getFloats(d.corners, 12);
            d.plateType = r.get<std::int32_t>();
            d.channelDataType = r.get<std::int32_t>();
            const std::uint32_t channels = r.getCount(1);
            for (std::uint32_t j = 0; j < channels && r.ok; ++j) d.channels.push_back(r.getString());
            // Its geometry turns every load: a NaN, an infinity or a point beyond 1 km is a broken description, not a lab.
            for (float x : d.corners)
                if (!(std::abs(x) < 1e3f)) return "a force plate's corners are not finite metres within 1 km";
            for (float x : d.origin)
                if (!(std::abs(x) < 1e3f)) return "a force plate's origin is not finite metres within 1 km";
            if (r.ok) out.forcePlates.push_back(std::move(d));
        } else if (v.atLeast(4, 1)) {
            // Devices, cameras, assets: not needed; skipped by size.
        } else {
            return "a model definition of a type this decoder cannot skip before NatNet 4.1 (a device or camera)";
        }
        if (v.atLeast(4, 1)) {
            if (r.left < end) return "a model definition is longer than its size";
            r.skip(r.left - end);
        }
    }
    return r.ok ? nullptr : "model definitions do not fit the message";
}

void appendModelDefs(std::vector<std::uint8_t>& out, const ModelDefs& defs, const Version& v) {
    std::vector<std::uint8_t> p;
    Writer w{p};
    w.put(static_cast<std::int32_t>(defs.markerSets.size() + defs.rigidBodies.size() + defs.forcePlates.size()));
    for (const RigidBodyDef& d : defs.rigidBodies) {
        w.put<std::int32_t>(1);
        const std::size_t slot = w.sizeSlot(v);
        writeRigidBodyDef(w, d);
        w.patchSize(slot, v);
    }
    for (const MarkerSetDef& m : defs.markerSets) {
        w.put<std::int32_t>(0);
        const std::size_t slot = w.sizeSlot(v);
        w.putString(m.name);
        w.put(static_cast<std::int32_t>(m.markers.size()));
        for (const auto& name : m.markers) w.putString(name);
        w.patchSize(slot, v);
    }
    for (const ForcePlateDef& d : defs.forcePlates) {
        w.put<std::int32_t>(3);
        const std::size_t slot = w.sizeSlot(v);
        w.put(d.id);
        w.putString(d.serial);
        w.put(d.width);
        w.put(d.length);
        for (float x : d.origin) w.put(x);
        for (float x : d.calibration) w.put(x);
        for (float x : d.corners) w.put(x);
        w.put(d.plateType);
        w.put(d.channelDataType);
        w.put(static_cast<std::int32_t>(d.channels.size()));
        for (const auto& name : d.channels) w.putString(name);
        w.patchSize(slot, v);
    }
    appendMessage(out, kModelDef, p.data(), p.size());
}

bool ModelDefs::findMarker(std::uint32_t labeledId, std::string& modelName, std::string& markerName) const {
    const std::int32_t model = static_cast<std::int32_t>(labeledId >> 16);
    const std::uint32_t marker = labeledId & 0xffff;
    if (model == 0) return false;  // unlabelled
    const std::string* name = nullptr;
    for (const auto& b : rigidBodies)
        if (b.id == model) name = &b.name;
    for (const auto& s : skeletons)
        if (s.second == model) name = &s.first;
    if (!name) return false;
    for (const auto& set : markerSets)
        if (set.name == *name && marker >= 1 && marker <= set.markers.size()) {
            modelName = set.name;
            markerName = set.markers[marker - 1];
            return true;
        }
    return false;
}

}  // namespace rtmsk::natnet
