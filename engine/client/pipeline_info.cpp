#include "rtmsk/pipeline_info.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>

namespace rtmsk::pipeline {

namespace {
int indexOf(const std::vector<std::string>& names, const std::string& name) {
    const auto it = std::find(names.begin(), names.end(), name);
    return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}
}  // namespace

int Labels::findCoordinate(const std::string& name) const { return indexOf(coordinates, name); }
int Labels::findForce(const std::string& name) const { return indexOf(forces, name); }
int Labels::findJoint(const std::string& name) const { return indexOf(joints, name); }
int Labels::findActuator(const std::string& name) const { return indexOf(actuators, name); }
int Labels::findReaction(const std::string& name) const { return indexOf(reactions, name); }
int Labels::findContact(const std::string& name) const { return indexOf(contacts, name); }
FrameCounts Labels::getCounts() const {
    return {static_cast<std::uint32_t>(coordinates.size()), static_cast<std::uint32_t>(markers.size()),
            static_cast<std::uint32_t>(plateBodies.size()), static_cast<std::uint32_t>(joints.size()),
            static_cast<std::uint32_t>(actuators.size()), static_cast<std::uint32_t>(orientations.size()),
            static_cast<std::uint32_t>(reactions.size()),  static_cast<std::uint32_t>(contacts.size()),
            static_cast<std::uint32_t>(feet.size())};
}

std::vector<std::uint64_t> encodePipelineInfo(const Labels& l, const FrameLayout& outputLayout, std::uint64_t startedNs) {
    std::string text;
    auto put = [&](const std::string& s) { text.append(s).push_back('\0'); };
    put(l.modelName);
    put(l.modelFile);
    for (std::size_t i = 0; i < l.coordinates.size(); ++i) put(l.coordinates[i]), put(l.coordinateUnits[i]), put(l.forces[i]), put(l.forceUnits[i]);
    for (const auto& j : l.joints) put(j);
    for (const auto& m : l.markers) put(m);
    for (const auto& b : l.plateBodies) put(b);
    for (const auto& a : l.actuators) put(a);
    for (const auto& o : l.orientations) put(o);
    for (const auto& r : l.reactions) put(r);
    for (const auto& c : l.contacts) put(c);
    for (const auto& f : l.feet) put(f);
    for (const auto& s : l.stamps) put(s);
    PipelineInfo info{};
    info.layoutVersion = PipelineInfo::kLayoutVersion;
    info.numStamps = static_cast<std::uint32_t>(l.stamps.size());
    info.counts = l.getCounts();
    info.startedNs = startedNs;
    info.output = outputLayout;
    info.textBytes = static_cast<std::uint32_t>(text.size());
    const std::size_t parents = sizeof(std::int32_t) * l.jointParent.size();
    std::vector<std::uint64_t> words((sizeof info + parents + text.size() + 7) / 8, 0);
    char* out = reinterpret_cast<char*>(words.data());
    std::memcpy(out, &info, sizeof info);
    for (std::size_t j = 0; j < l.jointParent.size(); ++j) {
        const std::int32_t p = l.jointParent[j];
        std::memcpy(out + sizeof info + 4 * j, &p, 4);
    }
    std::memcpy(out + sizeof info + parents, text.data(), text.size());
    return words;
}

Labels decodePipelineInfo(const PipelineInfo& info, std::size_t bytes) {
    if (bytes < sizeof info) throw std::runtime_error("pipeline info of " + std::to_string(bytes) + " bytes is truncated");
    if (info.layoutVersion != PipelineInfo::kLayoutVersion)
        throw std::runtime_error("the pipeline publishes frame layout " + std::to_string(info.layoutVersion) + ", this reader understands " +
                                 std::to_string(PipelineInfo::kLayoutVersion));
    const FrameCounts& c = info.counts;
    // Bounds before any arithmetic on the counts: a forged count must not
    // overflow a size or send a reader past its mapping.
    if (c.coordinates > kMaxCoordinates || c.markers > kMaxMarkers || c.plates > kMaxPlates || c.joints > kMaxJoints || c.actuators > kMaxActuators ||
        c.orientations > kMaxOrientations || c.reactions > kMaxReactions || c.contacts > kMaxContacts || c.feet > kMaxFeet)
        throw std::runtime_error("pipeline info is implausible (" + std::to_string(c.coordinates) + " coordinates, " + std::to_string(c.markers) +
                                 " markers, " + std::to_string(c.plates) + " plates, " + std::to_string(c.joints) + " joints, " +
                                 std::to_string(c.actuators) + " actuators, " + std::to_string(c.orientations) + " orientations, " +
                                 std::to_string(c.reactions) + " reactions, " + std::to_string(c.contacts) + " contacts, " +
                                 std::to_string(c.feet) + " feet)");
    const FrameLayout expected = FrameLayout::make(c, info.output.fields);
    if (std::memcmp(&expected, &info.output, sizeof expected) != 0)
        throw std::runtime_error("pipeline info is inconsistent: its output layout does not follow from its counts");
    const std::size_t parents = 4ull * c.joints;
    if (info.numStamps != kNumStamps || sizeof info + parents + info.textBytes > bytes)
        throw std::runtime_error("pipeline info is inconsistent (" + std::to_string(info.numStamps) + " stamps, " + std::to_string(info.textBytes) +
                                 " bytes of labels in " + std::to_string(bytes) + " bytes)");
    const char* base = reinterpret_cast<const char*>(&info);
    const char* text = base + sizeof info + parents;
    std::size_t at = 0;
    auto next = [&]() {
        const void* nul = at < info.textBytes ? std::memchr(text + at, '\0', info.textBytes - at) : nullptr;
        if (!nul) throw std::runtime_error("pipeline info: its labels end early");
        std::string s(text + at, static_cast<const char*>(nul));
        at += s.size() + 1;
        return s;
    };
    Labels l;
    l.modelName = next();
    l.modelFile = next();
    for (std::uint32_t i = 0; i < c.coordinates; ++i) {
        l.coordinates.push_back(next());
        l.coordinateUnits.push_back(next());
        l.forces.push_back(next());
        l.forceUnits.push_back(next());
    }
    for (std::uint32_t j = 0; j < c.joints; ++j) {
        l.joints.push_back(next());
        std::int32_t p;
        std::memcpy(&p, base + sizeof info + 4 * j, 4);
        l.jointParent.push_back(p);
    }
    for (std::uint32_t m = 0; m < c.markers; ++m) l.markers.push_back(next());
    for (std::uint32_t p = 0; p < c.plates; ++p) l.plateBodies.push_back(next());
    for (std::uint32_t a = 0; a < c.actuators; ++a) l.actuators.push_back(next());
    for (std::uint32_t o = 0; o < c.orientations; ++o) l.orientations.push_back(next());
    for (std::uint32_t r = 0; r < c.reactions; ++r) l.reactions.push_back(next());
    for (std::uint32_t k = 0; k < c.contacts; ++k) l.contacts.push_back(next());
    for (std::uint32_t k = 0; k < c.feet; ++k) l.feet.push_back(next());
    for (std::uint32_t s = 0; s < info.numStamps; ++s) l.stamps.push_back(next());
    return l;
}

}  // namespace rtmsk::pipeline
