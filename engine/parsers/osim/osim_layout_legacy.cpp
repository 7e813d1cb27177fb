// The older layouts (10901, 20302/20303, 30000): each body holds the joint to its parent.
#include "parsers/osim/osim_reader.hpp"

namespace rtmsk::osim {

using xml::child;
using xml::childText;
using xml::errorAt;

void OsimReader::loadLegacy(const XMLElement* modelEl) {
    const auto* bodies = objects(child(modelEl, "BodySet"));
    if (!bodies) throw errorAt(src_, modelEl, "model has neither a <JointSet> nor a <BodySet>");
    // Pass 1: bodies, so that joints can refer to parents listed later.
    for (const XMLElement* b = bodies->FirstChildElement(); b; b = b->NextSiblingElement()) {
        if (std::string(b->Name()) != "Body") throw errorAt(src_, b, "<" + std::string(b->Name()) + "> in BodySet is not supported");
        const std::string bn = xml::name(b);
        if (bn == "ground") {
            model_.bodies[0].name = "ground";
            bodyByName_["ground"] = 0;
            if (const auto* wraps = objects(child(b, "WrapObjectSet")))
                for (const XMLElement* w = wraps->FirstChildElement(); w; w = w->NextSiblingElement()) bodyWraps_.push_back({"ground", w});
            continue;
        }
        if (findBody(bn) >= 0) throw errorAt(src_, b, "body '" + bn + "' is defined twice");
        addBody(readBody(b, true));
    }
    // Pass 2: the joint inside each body.
    for (const XMLElement* b = bodies->FirstChildElement(); b; b = b->NextSiblingElement()) {
        const std::string bn = xml::name(b);
        const XMLElement* wrapper = child(b, "Joint");
        const XMLElement* j = wrapper ? wrapper->FirstChildElement() : nullptr;
        if (bn == "ground") continue;
        if (!j) throw errorAt(src_, b, "body '" + bn + "' has no joint");
        checkJointTag(j);
        Joint joint;
        joint.name = xml::name(j);
        joint.type = jointTypeOf(j->Name());
        joint.childBody = findBody(bn);
        joint.parentBody = requireBody(childText(j, "parent_body"), child(j, "parent_body") ? child(j, "parent_body") : j);
        joint.X_PF = offset(xml::childVec3(src_, j, "location_in_parent"), xml::childVec3(src_, j, "orientation_in_parent"));
        joint.X_BM = offset(xml::childVec3(src_, j, "location"), xml::childVec3(src_, j, "orientation"));
        joint.parentFrameName = model_.bodies[static_cast<std::size_t>(joint.parentBody)].name + "_offset";
        joint.childFrameName = bn + "_offset";
        readJointBody(j, joint, objects(child(j, "CoordinateSet")));
        addJoint(std::move(joint));
    }
    if (const auto* markers = objects(child(modelEl, "MarkerSet")))
        for (const XMLElement* m = markers->FirstChildElement(); m; m = m->NextSiblingElement()) {
            if (std::string(m->Name()) != "Marker") throw errorAt(src_, m, "<" + std::string(m->Name()) + "> in MarkerSet is not supported");
            const auto* bodyEl = child(m, "body");
            addMarker(m, requireBody(xml::text(bodyEl), bodyEl ? bodyEl : m), xml::childVec3(src_, m, "location"));
        }
}

}  // namespace rtmsk::osim
