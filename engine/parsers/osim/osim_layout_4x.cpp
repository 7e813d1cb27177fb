// The 4.x layout (format 40000 and later): BodySet and JointSet, offset
// frames owned by joints and bodies, sockets, OpenSense's IMU components.
#include <tuple>
#include <unordered_set>

#include "parsers/osim/osim_reader.hpp"

namespace rtmsk::osim {

using xml::child;
using xml::childText;
using xml::errorAt;

void OsimReader::load4x(const XMLElement* modelEl) {
    if (const auto* bodies = objects(child(modelEl, "BodySet")))
        for (const XMLElement* b = bodies->FirstChildElement(); b; b = b->NextSiblingElement()) {
            if (std::string(b->Name()) != "Body")
                throw errorAt(src_, b, "<" + std::string(b->Name()) + "> in BodySet is not supported");
            if (findBody(xml::name(b)) >= 0) throw errorAt(src_, b, "body '" + xml::name(b) + "' is defined twice");
            addBody(readBody(b, false));
        }
    resolveBodyFrames();
    const auto* joints = objects(child(modelEl, "JointSet"));
    // Offset frames first: a joint may name a frame declared by another joint.
    if (joints)
        for (const XMLElement* j = joints->FirstChildElement(); j; j = j->NextSiblingElement())
            if (const auto* fr = child(j, "frames"))
                for (const XMLElement* f = fr->FirstChildElement(); f; f = f->NextSiblingElement()) {
                    if (std::string(f->Name()) != "PhysicalOffsetFrame")
                        throw errorAt(src_, f, "frame type <" + std::string(f->Name()) + "> is not supported");
                    pendingFrames_.push_back({xml::name(j) + "/" + xml::name(f), f});
                }
    resolvePendingFrames();
    if (joints)
        for (const XMLElement* j = joints->FirstChildElement(); j; j = j->NextSiblingElement()) {
            checkJointTag(j);
            Joint joint;
            joint.name = xml::name(j);
            joint.type = jointTypeOf(j->Name());
            const auto [parentBody, X_PF] = resolveFrame(childText(j, "socket_parent_frame"), joint.name, child(j, "socket_parent_frame"));
            const auto [childBody, X_BM] = resolveFrame(childText(j, "socket_child_frame"), joint.name, child(j, "socket_child_frame"));
            if (childBody == 0) throw errorAt(src_, j, "joint '" + joint.name + "' has ground as its child");
            joint.parentBody = parentBody;
            joint.childBody = childBody;
            joint.X_PF = X_PF;
            joint.X_BM = X_BM;
            joint.parentFrameName = xml::lastPathComponent(childText(j, "socket_parent_frame"));
            joint.childFrameName = xml::lastPathComponent(childText(j, "socket_child_frame"));
            const XMLElement* coordList = child(j, "coordinates");
            if (!coordList) coordList = objects(child(j, "CoordinateSet"));
            readJointBody(j, joint, coordList);
            addJoint(std::move(joint));
        }
    if (const auto* markers = objects(child(modelEl, "MarkerSet")))
        for (const XMLElement* m = markers->FirstChildElement(); m; m = m->NextSiblingElement()) {
            if (std::string(m->Name()) != "Marker") throw errorAt(src_, m, "<" + std::string(m->Name()) + "> in MarkerSet is not supported");
            const auto [body, X_BF] = resolveFrame(childText(m, "socket_parent_frame"), "", m);
            addMarker(m, body, X_BF * xml::childVec3(src_, m, "location"));
        }
}

// Offset frames owned by bodies: "/bodyset/<body>/<frame>".
void OsimReader::resolveBodyFrames() {
    for (const auto& [bodyName, f] : bodyFrames_)
        frames_["bodyset/" + bodyName + "/" + xml::name(f)] = {findBody(bodyName),
                                                              offset(xml::childVec3(src_, f, "translation"), xml::childVec3(src_, f, "orientation"))};
}

// OpenSense's IMU components (ComponentSet), each on a frame.
void OsimReader::loadImus(const XMLElement* modelEl) {
    const auto* objs = objects(child(modelEl, "ComponentSet"));
    for (const XMLElement* c = objs ? objs->FirstChildElement() : nullptr; c; c = c->NextSiblingElement()) {
        if (std::string(c->Name()) != "IMU") {
            warnOnce("component:" + std::string(c->Name()), "component is not used by rtmsk, ignored", c);
            continue;
        }
        Imu imu;
        imu.name = xml::name(c);
        const std::string frame = childText(c, "socket_frame");
        if (frame.empty()) throw errorAt(src_, c, "IMU '" + imu.name + "' names no <socket_frame>");
        std::tie(imu.body, imu.X_BS) = resolveFrame(frame, "", child(c, "socket_frame"));
        model_.imus.push_back(imu);
    }
}

void OsimReader::resolvePendingFrames() {
    // Frames may be parented on other frames of the same joint; resolve in
    // passes until nothing changes (each pass is linear in the frames left).
    std::unordered_set<std::string> pendingNames;
    for (const auto& p : pendingFrames_) pendingNames.insert(p.first);
    while (!pendingFrames_.empty()) {
        std::vector<std::pair<std::string, const XMLElement*>> unresolved;
        for (const auto& [name, f] : pendingFrames_) {
            const std::string jointName = name.substr(0, name.find('/'));
            const std::string parent = childText(f, "socket_parent");
            const std::string leaf = xml::lastPathComponent(parent);
            const std::string sibling = jointName + "/" + leaf;
            const bool parentIsFrame = frames_.count(sibling) > 0 && parent.find("bodyset") == std::string::npos;
            const int body = findBody(leaf);
            if (!parentIsFrame && body < 0) {
                if (!pendingNames.count(sibling))
                    throw errorAt(src_, f, "offset frame '" + name + "' is attached to '" + parent + "', which does not exist");
                unresolved.emplace_back(name, f);
                continue;
            }
            const auto base = parentIsFrame ? frames_.at(sibling) : std::pair<int, Transform>{body, Transform{}};
            const Transform X = offset(xml::childVec3(src_, f, "translation"), xml::childVec3(src_, f, "orientation"));
            frames_[name] = {base.first, base.second * X};
            pendingNames.erase(name);
        }
        if (unresolved.size() == pendingFrames_.size()) throw errorAt(src_, unresolved.front().second, "offset frames form a cycle");
        pendingFrames_.swap(unresolved);
    }
}

}  // namespace rtmsk::osim
