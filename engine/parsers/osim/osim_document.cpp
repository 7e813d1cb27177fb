#include "parsers/osim/osim_document.hpp"

#include <cmath>

#include "common/error.hpp"

namespace rtmsk {

using tinyxml2::XMLElement;
using xml::firstChild;
using xml::forEachChild;
using xml::objectsOf;

namespace {

XMLElement* makeMarkerElement(tinyxml2::XMLDocument& doc, bool modern, const MarkerSpec& m) {
    XMLElement* el = doc.NewElement("Marker");
    el->SetAttribute("name", m.name.c_str());
    XMLElement* frame = doc.NewElement(modern ? "socket_parent_frame" : "body");
    frame->SetText(modern ? (m.body == "ground" ? "/ground" : ("/bodyset/" + m.body).c_str()) : m.body.c_str());
    el->InsertEndChild(frame);
    XMLElement* loc = doc.NewElement("location");
    xml::setVec3(loc, m.location);
    el->InsertEndChild(loc);
    XMLElement* fixed = doc.NewElement("fixed");
    fixed->SetText(m.fixed ? "true" : "false");
    el->InsertEndChild(fixed);
    return el;
}

// OpenSim's Model::updateMarkerSet: a marker of the same name is replaced, a new one appended.

// The angles OpenSim's <orientation> holds (body-fixed X, Y, Z) of a rotation.
Eigen::Vector3d toBodyFixedXYZ(const Eigen::Matrix3d& R) {
    const double b = std::asin(std::clamp(R(0, 2), -1.0, 1.0));
    return {std::atan2(-R(1, 2), R(2, 2)), b, std::atan2(-R(0, 1), R(0, 0))};
}

}  // namespace

std::vector<MarkerSpec> readMarkerSetFile(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* root = &xml::loadDocument(doc, path);
    if (std::string(root->Name()) == "OpenSimDocument") root = root->FirstChildElement("MarkerSet");
    if (!root || std::string(root->Name()) != "MarkerSet") throw makeError(path, 1, "no <MarkerSet> element: not a marker set file");
    const xml::Source src{path};
    std::vector<MarkerSpec> markers;
    const XMLElement* objs = root->FirstChildElement("objects");
    for (const XMLElement* m = objs ? objs->FirstChildElement("Marker") : nullptr; m; m = m->NextSiblingElement("Marker")) {
        MarkerSpec spec;
        spec.name = xml::name(m);
        if (const auto* b = m->FirstChildElement("body")) spec.body = xml::text(b);
        else spec.body = xml::lastPathComponent(xml::childText(m, "socket_parent_frame"));
        if (spec.name.empty() || spec.body.empty()) throw xml::errorAt(src, m, "<Marker> needs a name and a body");
        spec.location = xml::childVec3(src, m, "location");
        spec.fixed = xml::boolean(src, m->FirstChildElement("fixed"), false);
        markers.push_back(spec);
    }
    return markers;
}

OsimDocument::OsimDocument(const std::string& file) : src_{file} {
    const XMLElement* root = &xml::loadDocument(doc_, file);
    XMLElement* r = doc_.RootElement();
    model_ = std::string(root->Name()) == "Model" ? r : r->FirstChildElement("Model");
    if (!model_) throw makeError(file, root->GetLineNum(), "no <Model> element: not an OpenSim model file");
    if (firstChild(model_, "SimbodyEngine") || firstChild(model_, "DynamicsEngine"))
        throw makeError(file, model_->GetLineNum(),
                        "this model's format (before 20302: sets inside <SimbodyEngine>) cannot be edited; open and save it in "
                        "OpenSim 4 first");
    modern_ = firstChild(model_, "JointSet") != nullptr;
    indexFrames();
}

Model OsimDocument::load(LoadReport* report) const { return loadOsimModelFromString(print(), src_.file, report); }

std::string OsimDocument::print() const {
    tinyxml2::XMLPrinter printer;
    doc_.Print(&printer);
    return printer.CStr();
}

XMLElement* OsimDocument::updSetObjects(const char* setName, bool create) {
    XMLElement* set = firstChild(model_, setName);
    if (!set && create) {
        set = doc_.NewElement(setName);
        set->SetAttribute("name", "");
        model_->InsertEndChild(set);
    }
    XMLElement* objs = objectsOf(set);
    if (!objs && set && create) objs = static_cast<XMLElement*>(set->InsertFirstChild(doc_.NewElement("objects")));
    return objs;
}

std::string OsimDocument::findBaseBody(const std::string& reference, const std::string& owningJoint) const {
    std::string ref = xml::trim(reference);
    std::string joint = owningJoint;
    for (int depth = 0; depth < 64; ++depth) {
        std::string key;
        if (const auto js = ref.find("jointset/"); js != std::string::npos) key = ref.substr(js + 9);
        else if (!joint.empty()) key = joint + "/" + xml::lastPathComponent(ref);
        const auto it = key.empty() ? frames_.end() : frames_.find(key);
        if (it == frames_.end()) return xml::lastPathComponent(ref);
        joint = key.substr(0, key.find('/'));
        ref = it->second;
    }
    throw makeError(src_.file, 0, "offset frames form a cycle at '" + reference + "'");
}

std::string OsimDocument::findElementBody(const XMLElement* el) const {
    if (const auto* b = el->FirstChildElement("body")) return xml::text(b);
    if (const auto* f = el->FirstChildElement("socket_parent_frame")) return findBaseBody(xml::text(f));
    if (const auto* f = el->FirstChildElement("socket_frame")) return findBaseBody(xml::text(f));
    return {};
}

std::vector<std::string> OsimDocument::getOffsetFrameNames() {
    std::vector<std::string> names;
    if (modern_) {
        forEachChild(objectsOf(firstChild(model_, "JointSet")), [&](XMLElement* j) {
            forEachChild(firstChild(j, "frames"), [&](XMLElement* f) { names.push_back(xml::name(f)); });
        });
    } else {
        // OpenSim's upgrade of the nested layout makes "<parent>_offset" and "<child>_offset" per joint.
        forEachChild(objectsOf(firstChild(model_, "BodySet")), [&](XMLElement* b) {
            const XMLElement* wrapper = firstChild(b, "Joint");
            const XMLElement* j = wrapper ? wrapper->FirstChildElement() : nullptr;
            if (!j) return;
            names.push_back(xml::childText(j, "parent_body") + "_offset");
            names.push_back(xml::name(b) + "_offset");
        });
    }
    return names;
}

void OsimDocument::indexFrames() {
    if (!modern_) return;
    forEachChild(objectsOf(firstChild(model_, "JointSet")), [&](XMLElement* j) {
        forEachChild(firstChild(j, "frames"),
                     [&](XMLElement* f) { frames_[xml::name(j) + "/" + xml::name(f)] = xml::childText(f, "socket_parent"); });
    });
}

void OsimDocument::mergeMarkerSet(const std::vector<MarkerSpec>& markers) {
    XMLElement* objs = updSetObjects("MarkerSet", true);
    for (const auto& m : markers) {
        for (XMLElement* e = objs->FirstChildElement("Marker"); e; e = e->NextSiblingElement("Marker"))
            if (xml::name(e) == m.name) {
                objs->DeleteChild(e);
                break;
            }
        objs->InsertEndChild(makeMarkerElement(doc_, modern_, m));
    }
}

std::string OsimDocument::printMarkerSet() {
    tinyxml2::XMLDocument out;
    out.InsertEndChild(out.NewDeclaration());
    XMLElement* root = out.NewElement("OpenSimDocument");
    root->SetAttribute("Version", doc_.RootElement()->IntAttribute("Version", 40000));
    out.InsertEndChild(root);
    XMLElement* set = out.NewElement("MarkerSet");
    set->SetAttribute("name", "");
    root->InsertEndChild(set);
    XMLElement* objs = out.NewElement("objects");
    set->InsertEndChild(objs);
    forEachChild(updSetObjects("MarkerSet", false), [&](XMLElement* m) { objs->InsertEndChild(m->DeepClone(&out)); });
    tinyxml2::XMLPrinter printer;
    out.Print(&printer);
    return printer.CStr();
}

void OsimDocument::addImus(const std::vector<Imu>& imus, const Model& model) {
    XMLElement* bodies = objectsOf(firstChild(model_, "BodySet"));
    if (!bodies || !modern_)
        throw makeError(src_.file, model_->GetLineNum(),
                        "only OpenSim 4 model files can be calibrated (this one has no <JointSet>); open and save it in OpenSim 4 first");
    XMLElement* componentSet = xml::childOrNew(doc_, model_, "ComponentSet");
    if (!componentSet->Attribute("name")) componentSet->SetAttribute("name", "componentset");
    XMLElement* components = xml::childOrNew(doc_, componentSet, "objects");
    for (const Imu& imu : imus) {
        const std::string& bodyName = model.bodies[static_cast<std::size_t>(imu.body)].name;
        XMLElement* body = nullptr;
        for (XMLElement* b = bodies->FirstChildElement("Body"); b && !body; b = b->NextSiblingElement("Body"))
            if (xml::name(b) == bodyName) body = b;
        if (!body) throw makeError(src_.file, bodies->GetLineNum(), "no <Body name=\"" + bodyName + "\">");
        XMLElement* owned = xml::childOrNew(doc_, body, "components");
        XMLElement* frame = nullptr;
        for (XMLElement* f = owned->FirstChildElement("PhysicalOffsetFrame"); f && !frame; f = f->NextSiblingElement("PhysicalOffsetFrame"))
            if (xml::name(f) == imu.name) frame = f;
        if (!frame) {
            frame = owned->InsertEndChild(doc_.NewElement("PhysicalOffsetFrame"))->ToElement();
            frame->SetAttribute("name", imu.name.c_str());
            xml::childOrNew(doc_, frame, "socket_parent")->SetText("..");
        }
        xml::setVec3(xml::childOrNew(doc_, frame, "translation"), imu.X_BS.p);
        xml::setVec3(xml::childOrNew(doc_, frame, "orientation"), toBodyFixedXYZ(imu.X_BS.R));
        bool listed = false;
        for (XMLElement* c = components->FirstChildElement("IMU"); c && !listed; c = c->NextSiblingElement("IMU")) listed = xml::name(c) == imu.name;
        if (!listed) {
            XMLElement* c = components->InsertEndChild(doc_.NewElement("IMU"))->ToElement();
            c->SetAttribute("name", imu.name.c_str());
            xml::childOrNew(doc_, c, "socket_frame")->SetText(("/bodyset/" + bodyName + "/" + imu.name).c_str());
        }
    }
}

}  // namespace rtmsk
