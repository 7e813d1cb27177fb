// Reads an .osim file: the document, what every section shares (lookups,
// functions, frame paths), and the order the sections are read in
// (osim_reader.hpp lists where each section is read).
#include <map>
#include <set>
#include <stdexcept>

#include "common/error.hpp"
#include "parsers/osim/osim_reader.hpp"

namespace rtmsk {
namespace osim {

using xml::child;
using xml::childText;
using xml::errorAt;

namespace {

// Model children the loader knows: read (bodies, joints, forces, ...), skipped
// silently (credits, units, ...) or skipped with a warning (kIgnoredWithWarning).
// Anything else is warned about as unknown.
const std::set<std::string> kKnownModelChildren = {
    "ForceSet", "ContactGeometrySet", "ControllerSet", "ProbeSet", "ModelVisualPreferences", "WrapObjectSet",
    "FrameGeometry", "attached_geometry", "VisibleObject", "credits", "publications", "length_units",
    "force_units", "defaults", "validateForces", "assembly_accuracy", "ComponentSet", "components",
    "MarkerSet_file", "gravity", "Ground", "BodySet", "JointSet", "ConstraintSet", "MarkerSet",
    "DynamicsEngine", "SimbodyEngine", "AnalysisSet", "ContactGeometries"};

const std::map<std::string, std::string> kIgnoredWithWarning = {
    {"ContactGeometrySet", "contact geometry is not used by kinematics"},
    {"ControllerSet", "controllers are not used by kinematics"},
    {"ProbeSet", "probes are not used by kinematics"},
    {"WrapObjectSet", "wrap objects only shape muscle paths"},
};

}  // namespace

Model OsimReader::load(tinyxml2::XMLDocument& doc) {
    const XMLElement* root = &xml::getRoot(doc, src_.file);
    const XMLElement* modelEl = nullptr;
    if (std::string(root->Name()) == "OpenSimDocument") {
        model_.fileVersion = root->IntAttribute("Version", 0);
        modelEl = root->FirstChildElement("Model");
    } else if (std::string(root->Name()) == "Model") {
        modelEl = root;
    }
    if (!modelEl)
        throw errorAt(src_, root, "no <Model> element: this is not an OpenSim model file (root is <" +
                                      std::string(root->Name()) + ">)");
    model_.name = xml::name(modelEl);
    model_.sourceFile = src_.file;
    const std::string units = childText(modelEl, "length_units");
    if (!units.empty() && units != "meters" && units != "m")
        throw errorAt(src_, child(modelEl, "length_units"), "length units '" + units + "' are not supported; use meters");
    if (const auto* g = child(modelEl, "gravity")) model_.gravity = xml::vec3(src_, g);

    Body ground;
    ground.name = "ground";
    addBody(ground);

    // Very old files (10901) put the sets inside a <SimbodyEngine>.
    const XMLElement* sets = modelEl;
    if (const auto* engine = child(modelEl, "SimbodyEngine")) sets = engine;
    else if (const auto* engine2 = child(modelEl, "DynamicsEngine")) sets = engine2->FirstChildElement();

    for (const XMLElement* c = modelEl->FirstChildElement(); c; c = c->NextSiblingElement()) {
        const std::string tag = c->Name();
        if (kIgnoredWithWarning.count(tag)) {
            if (hasContent(c)) warnOnce(tag, kIgnoredWithWarning.at(tag), c);
        }
        else if (!kKnownModelChildren.count(tag))
            warnOnce(tag, "unknown model element, ignored", c);
    }

    warnAboutUnmodelledForces(child(modelEl, "ForceSet"));
    if (child(sets, "JointSet")) load4x(sets);
    else loadLegacy(sets);

    loadConstraints(child(sets, "ConstraintSet"));
    loadImus(modelEl);
    if (const XMLElement* ground = child(modelEl, "Ground"); ground && objects(child(ground, "WrapObjectSet")))
        for (const XMLElement* w = objects(child(ground, "WrapObjectSet"))->FirstChildElement(); w; w = w->NextSiblingElement())
            bodyWraps_.push_back({"ground", w});
    loadWrapObjects();
    loadPaths(child(modelEl, "ForceSet"));
    loadLimitForces(child(modelEl, "ForceSet"));
    model_.finalize();
    return std::move(model_);
}

void OsimReader::warnOnce(const std::string& kind, const std::string& why, const XMLElement* el) {
    if (!warned_.insert(kind).second) return;
    const std::string msg = src_.file + ":" + std::to_string(el->GetLineNum()) + ": warning: <" + kind + "> " + why;
    if (report_) report_->warnings.push_back(msg);
}

int OsimReader::requireBody(const std::string& bodyName, const XMLElement* where) {
    const int b = findBody(bodyName);
    if (b < 0) throw errorAt(src_, where, "unknown body '" + bodyName + "'");
    return b;
}

ScalarFunction OsimReader::readFunction(const XMLElement* el) {
    const std::string tag = el->Name();
    if (tag == "function" || tag == "coupled_coordinates_function") {
        const XMLElement* inner = el->FirstChildElement();
        if (!inner) throw errorAt(src_, el, "<" + tag + "> is empty");
        return readFunction(inner);
    }
    try {
        if (tag == "Constant") return ScalarFunction::constant(xml::childNumber(src_, el, "value", 0.0));
        if (tag == "LinearFunction") {
            const auto c = xml::doubles(src_, child(el, "coefficients"));
            if (c.size() != 2) throw errorAt(src_, el, "<LinearFunction> needs 2 coefficients (slope intercept)");
            return ScalarFunction::linear(c[0], c[1]);
        }
        if (tag == "PolynomialFunction") return ScalarFunction::polynomial(xml::doubles(src_, child(el, "coefficients")));
        if (tag == "SimmSpline" || tag == "NaturalCubicSpline")
            return ScalarFunction::cubicSpline(xml::doubles(src_, child(el, "x")), xml::doubles(src_, child(el, "y")));
        if (tag == "PiecewiseLinearFunction")
            return ScalarFunction::piecewiseLinear(xml::doubles(src_, child(el, "x")), xml::doubles(src_, child(el, "y")));
        if (tag == "MultiplierFunction") {
            const auto* f = child(el, "function");
            if (!f) throw errorAt(src_, el, "<MultiplierFunction> has no <function>");
            return readFunction(f).scaled(xml::childNumber(src_, el, "scale", 1.0));
        }
    } catch (const std::invalid_argument& e) {
        throw errorAt(src_, el, "<" + tag + ">: " + e.what());
    }
    throw errorAt(src_, el, "function type <" + tag + "> is not supported (supported: Constant, LinearFunction, "
                            "PolynomialFunction, SimmSpline, NaturalCubicSpline, PiecewiseLinearFunction, MultiplierFunction)");
}

// The function of a TransformAxis: legacy files wrap it in <function>, 4.x
// files name the function element itself "function".
const XMLElement* OsimReader::findAxisFunction(const XMLElement* axisEl) {
    if (const auto* f = child(axisEl, "function")) return f;
    for (const XMLElement* c = axisEl->FirstChildElement(); c; c = c->NextSiblingElement())
        if (xml::name(c) == "function") return c;
    return nullptr;
}

// Offset frames are owned by a joint: "name" inside that joint, or
// "/jointset/<joint>/<name>" from anywhere. Anything else names a body.
std::pair<int, Transform> OsimReader::resolveFrame(const std::string& path, const std::string& owningJoint, const XMLElement* where) {
    const std::string leaf = xml::lastPathComponent(path);
    if (const auto it = frames_.find(owningJoint + "/" + path); it != frames_.end()) return it->second;
    const auto js = path.find("jointset/");
    if (js != std::string::npos)
        if (const auto it = frames_.find(path.substr(js + 9)); it != frames_.end()) return it->second;
    const auto bs = path.find("bodyset/");
    if (bs != std::string::npos)
        if (const auto it = frames_.find(path.substr(bs)); it != frames_.end()) return it->second;
    const int b = findBody(leaf);
    if (b < 0) throw errorAt(src_, where, "cannot resolve frame '" + path + "': no body or offset frame of that name");
    return {b, Transform{}};
}

void OsimReader::warnAboutUnmodelledForces(const XMLElement* forceSet) {
    const XMLElement* objs = objects(forceSet);
    for (const XMLElement* f = objs ? objs->FirstChildElement() : nullptr; f; f = f->NextSiblingElement()) {
        const std::string type = f->Name();
        // Read in full: muscles (path and physiology: static optimisation; inverse
        // dynamics leaves them out, as OpenSim's ID with forces_to_exclude = muscles),
        // coordinate limit forces, and the actuators on the skeleton (a tool's reserves).
        if (type.find("Muscle") != std::string::npos || type == "CoordinateLimitForce" || type == "CoordinateActuator" ||
            type == "PointActuator" || type == "TorqueActuator")
            continue;
        if (child(f, "GeometryPath"))
            warnOnce("force:" + type, "'" + xml::name(f) + "' (and any other " + type +
                                          "): its path is read (lengths, scaling) but its force is not modelled, so inverse dynamics "
                                          "and static optimisation do without it", f);
        else
            warnOnce("force:" + type, "'" + xml::name(f) + "' (and any other " + type +
                                          "): not modelled, so inverse dynamics and static optimisation do without it", f);
    }
}

}  // namespace osim

Model loadOsimModel(const std::string& path, LoadReport* report) {
    tinyxml2::XMLDocument doc;
    xml::loadDocument(doc, path);
    return osim::OsimReader(path, report).load(doc);
}

Model loadOsimModelFromString(const std::string& xmlText, const std::string& nameForMessages, LoadReport* report) {
    tinyxml2::XMLDocument doc;
    if (const auto rc = doc.Parse(xmlText.c_str()); rc != tinyxml2::XML_SUCCESS && rc != tinyxml2::XML_ERROR_EMPTY_DOCUMENT)
        throw makeError(nameForMessages, doc.ErrorLineNum(), std::string("malformed XML: ") + doc.ErrorStr());
    return osim::OsimReader(nameForMessages, report).load(doc);
}

}  // namespace rtmsk
