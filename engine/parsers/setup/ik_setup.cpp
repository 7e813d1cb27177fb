#include "parsers/setup/ik_setup.hpp"

#include <filesystem>

#include "common/error.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk {

using tinyxml2::XMLElement;
namespace fs = std::filesystem;

namespace {

std::vector<IkTaskSpec> readTasks(const xml::Source& src, const XMLElement* set) {
    std::vector<IkTaskSpec> tasks;
    const XMLElement* objs = xml::child(set, "objects");
    if (!objs) return tasks;
    for (const XMLElement* t = objs->FirstChildElement(); t; t = t->NextSiblingElement()) {
        const std::string tag = t->Name();
        IkTaskSpec spec;
        if (tag == "IKMarkerTask") spec.kind = IkTaskSpec::Kind::Marker;
        else if (tag == "IKCoordinateTask") spec.kind = IkTaskSpec::Kind::Coordinate;
        else throw xml::errorAt(src, t, "unknown IK task type <" + tag + ">");
        spec.name = xml::name(t);
        if (spec.name.empty()) throw xml::errorAt(src, t, "<" + tag + "> without a name");
        spec.apply = xml::boolean(src, xml::child(t, "apply"), true);
        spec.weight = xml::childNumber(src, t, "weight", 1.0);
        if (!(spec.weight >= 0)) throw xml::errorAt(src, t, "task '" + spec.name + "' has a negative or NaN weight");
        if (spec.kind == IkTaskSpec::Kind::Coordinate) {
            const std::string vt = xml::childText(t, "value_type");
            if (vt.empty() || vt == "default_value") spec.valueType = IkTaskSpec::ValueType::DefaultValue;
            else if (vt == "manual_value") spec.valueType = IkTaskSpec::ValueType::ManualValue;
            else if (vt == "from_file") spec.valueType = IkTaskSpec::ValueType::FromFile;
            else throw xml::errorAt(src, xml::child(t, "value_type"), "task '" + spec.name + "': unknown value_type '" + vt + "'");
            spec.manualValue = xml::childNumber(src, t, "value", 0.0);
        }
        tasks.push_back(spec);
    }
    return tasks;
}


}  // namespace

std::vector<IkTaskSpec> readIkTaskSetElement(const std::string& fileForMessages, const XMLElement* set) {
    return readTasks(xml::Source{fileForMessages}, set);
}

std::vector<IkTaskSpec> readIkTaskSet(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* root = &xml::loadDocument(doc, path);
    if (std::string(root->Name()) == "OpenSimDocument") root = root->FirstChildElement("IKTaskSet");
    if (!root || std::string(root->Name()) != "IKTaskSet") throw makeError(path, 1, "no <IKTaskSet> element");
    return readTasks(xml::Source{path}, root);
}

IkSetup readIkSetup(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* root = &xml::loadDocument(doc, path);
    const xml::Source src{path};
    const XMLElement* tool = nullptr;
    // OpenSim's own test files spell the element "InverseKinemtaticsTool".
    for (const char* tag : {"InverseKinematicsTool", "InverseKinemtaticsTool"}) {
        if (std::string(root->Name()) == tag) tool = root;
        if (!tool) tool = root->FirstChildElement(tag);
    }
    if (!tool) throw makeError(path, root->GetLineNum(), "no <InverseKinematicsTool> element: not an IK setup file");
    const fs::path base = fs::absolute(fs::path(path)).parent_path();
    IkSetup s;
    s.setupFile = path;
    s.toolName = xml::name(tool);
    s.modelFile = xml::resolveFile(base, xml::childText(tool, "model_file"));
    s.markerFile = xml::resolveFile(base, xml::childText(tool, "marker_file"));
    s.coordinateFile = xml::resolveFile(base, xml::childText(tool, "coordinate_file"));
    // As OpenSim's tool resolves them (it runs from the setup's folder): the
    // motion file and the results directory are both relative to that
    // folder; the error and marker-location reports go into the latter.
    s.resultsDirectory = xml::resolveFile(base, xml::childText(tool, "results_directory"));
    if (s.resultsDirectory.empty()) s.resultsDirectory = base.lexically_normal().string();
    s.outputMotionFile = xml::resolveFile(base, xml::childText(tool, "output_motion_file"));
    s.accuracy = xml::childNumber(src, tool, "accuracy", 1e-5);
    if (const auto* cw = xml::child(tool, "constraint_weight"); cw && !xml::text(cw).empty())
        s.constraintWeight = xml::number(src, cw, xml::NonFinite::InfinityAllowed);
    if (const auto* tr = xml::child(tool, "time_range"); tr && !xml::text(tr).empty()) {
        const auto v = xml::doubles(src, tr);
        if (v.size() != 2 || v[0] > v[1]) throw xml::errorAt(src, tr, "<time_range> needs two increasing times");
        s.timeRange = std::pair{v[0], v[1]};
    }
    s.reportErrors = xml::boolean(src, xml::child(tool, "report_errors"), true);
    s.reportMarkerLocations = xml::boolean(src, xml::child(tool, "report_marker_locations"), false);
    if (const XMLElement* ts = xml::child(tool, "IKTaskSet")) {
        if (const char* file = ts->Attribute("file")) {
            const std::string taskFile = xml::resolveFile(base, file);
            s.tasks = readIkTaskSet(taskFile);
        } else {
            s.tasks = readTasks(src, ts);
        }
    }
    if (s.markerFile.empty()) throw makeError(path, tool->GetLineNum(), "no <marker_file>");
    return s;
}

}  // namespace rtmsk
