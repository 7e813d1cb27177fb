#include "parsers/setup/so_setup.hpp"

#include <filesystem>

#include "common/error.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk {

using tinyxml2::XMLElement;
namespace fs = std::filesystem;

StaticOptimizationSetup readStaticOptimizationSetup(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* tool = &xml::loadToolElement(doc, path, "AnalyzeTool", "an analysis setup file");
    const xml::Source src{path};
    const fs::path base = fs::absolute(fs::path(path)).parent_path();
    StaticOptimizationSetup s;
    s.setupFile = path;
    s.toolName = xml::name(tool);
    s.modelFile = xml::resolveFile(base, xml::childText(tool, "model_file"));
    for (const auto& f : text::splitWhitespace(xml::childText(tool, "force_set_files")))
        if (const std::string file = xml::resolveFile(base, f); !file.empty()) s.forceSetFiles.push_back(file);
    s.replaceForceSet = xml::boolean(src, xml::child(tool, "replace_force_set"), false);
    s.resultsDirectory = xml::resolveFile(base, xml::childText(tool, "results_directory"));
    if (s.resultsDirectory.empty()) s.resultsDirectory = base.lexically_normal().string();
    s.coordinatesFile = xml::resolveFile(base, xml::childText(tool, "coordinates_file"));
    s.externalLoadsFile = xml::resolveFile(base, xml::childText(tool, "external_loads_file"));
    s.cutoffHz = xml::childNumber(src, tool, "lowpass_cutoff_frequency_for_coordinates", -1.0);
    s.initialTime = xml::childNumber(src, tool, "initial_time", s.initialTime);
    s.finalTime = xml::childNumber(src, tool, "final_time", s.finalTime);
    if (!xml::childText(tool, "states_file").empty())
        throw makeError(path, xml::child(tool, "states_file")->GetLineNum(), "a <states_file> is not supported; give <coordinates_file>");
    const XMLElement* so = nullptr;
    if (const auto* objs = xml::child(xml::child(tool, "AnalysisSet"), "objects"))
        for (const XMLElement* a = objs->FirstChildElement("StaticOptimization"); a && !so; a = a->NextSiblingElement("StaticOptimization"))
            if (xml::boolean(src, xml::child(a, "on"), true)) so = a;
    if (!so) throw makeError(path, tool->GetLineNum(), "the AnalysisSet holds no StaticOptimization that is on");
    if (const auto* objs = xml::child(xml::child(tool, "AnalysisSet"), "objects"))
        for (const XMLElement* a = objs->FirstChildElement(); a; a = a->NextSiblingElement())
            if (a != so && xml::boolean(src, xml::child(a, "on"), true)) s.otherAnalyses.push_back(std::string(a->Name()) + " '" + xml::name(a) + "'");
    s.startTime = xml::childNumber(src, so, "start_time", s.initialTime);
    s.endTime = xml::childNumber(src, so, "end_time", s.finalTime);
    s.stepInterval = static_cast<int>(xml::childNumber(src, so, "step_interval", 1.0));
    if (s.stepInterval < 1) throw xml::errorAt(src, xml::child(so, "step_interval"), "<step_interval> must be at least 1");
    s.activationExponent = xml::childNumber(src, so, "activation_exponent", 2.0);
    if (!(s.activationExponent > 1)) throw xml::errorAt(src, xml::child(so, "activation_exponent"), "<activation_exponent> must exceed 1");
    s.useMusclePhysiology = xml::boolean(src, xml::child(so, "use_muscle_physiology"), true);
    s.useModelForceSet = xml::boolean(src, xml::child(so, "use_model_force_set"), true);
    if (s.coordinatesFile.empty()) throw makeError(path, tool->GetLineNum(), "no <coordinates_file>");
    return s;
}

namespace {
// The ForceSet of a model file or of a force set file.
const XMLElement* findForceSet(const XMLElement* root, const std::string& path) {
    const XMLElement* set = root;
    if (std::string(set->Name()) == "OpenSimDocument") set = set->FirstChildElement();
    if (set && std::string(set->Name()) == "Model") set = set->FirstChildElement("ForceSet");
    if (!set || std::string(set->Name()) != "ForceSet") throw makeError(path, root->GetLineNum(), "no <ForceSet> element");
    return set;
}
}  // namespace

std::vector<std::string> readForceSetNames(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* set = findForceSet(&xml::loadDocument(doc, path), path);
    std::vector<std::string> names;
    const XMLElement* objs = set->FirstChildElement("objects");
    for (const XMLElement* f = objs ? objs->FirstChildElement() : nullptr; f; f = f->NextSiblingElement()) names.push_back(xml::name(f));
    return names;
}

std::vector<Actuator> readActuators(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* root = &xml::loadDocument(doc, path);
    const xml::Source src{path};
    const XMLElement* set = findForceSet(root, path);
    std::vector<Actuator> out;
    const XMLElement* objs = set->FirstChildElement("objects");
    for (const XMLElement* f = objs ? objs->FirstChildElement() : nullptr; f; f = f->NextSiblingElement()) {
        const std::string type = f->Name();
        if (type == "PathActuator" || type == "McKibbenActuator")
            throw xml::errorAt(src, f, type + " '" + xml::name(f) + "' is not supported by static optimisation yet "
                                                                    "(CoordinateActuator, PointActuator and TorqueActuator are)");
        if (type != "CoordinateActuator" && type != "PointActuator" && type != "TorqueActuator") continue;
        if (xml::boolean(src, xml::child(f, "isDisabled"), false) || !xml::boolean(src, xml::child(f, "appliesForce"), true)) continue;
        Actuator a;
        a.name = xml::name(f);
        const auto named = [&](const char* tag) { return xml::childReference(f, tag); };
        if (type == "CoordinateActuator") {
            a.coordinateName = named("coordinate");
        } else if (type == "PointActuator") {
            a.kind = Actuator::Kind::Point;
            a.bodyName = named("body");
            a.point = xml::childVec3(src, f, "point");
            a.pointIsGlobal = xml::boolean(src, xml::child(f, "point_is_global"), false);
            a.direction = xml::childVec3(src, f, "direction", Eigen::Vector3d::UnitX());
            a.forceIsGlobal = xml::boolean(src, xml::child(f, "force_is_global"), false);
            if (!(a.direction.norm() > 0)) throw xml::errorAt(src, f, "PointActuator '" + a.name + "' has a zero <direction>");
        } else {
            a.kind = Actuator::Kind::Torque;
            a.bodyName = named("bodyA");
            a.bodyBName = named("bodyB");
            a.direction = xml::childVec3(src, f, "axis", Eigen::Vector3d::UnitZ());
            a.torqueIsGlobal = xml::boolean(src, xml::child(f, "torque_is_global"), true);
            if (!(a.direction.norm() > 0)) throw xml::errorAt(src, f, "TorqueActuator '" + a.name + "' has a zero <axis>");
        }
        a.optimalForce = xml::childNumber(src, f, "optimal_force", 1.0);
        if (const auto* e = xml::child(f, "min_control"); e && !xml::text(e).empty()) a.minControl = xml::number(src, e, xml::NonFinite::InfinityAllowed);
        if (const auto* e = xml::child(f, "max_control"); e && !xml::text(e).empty()) a.maxControl = xml::number(src, e, xml::NonFinite::InfinityAllowed);
        out.push_back(a);
    }
    return out;
}

}  // namespace rtmsk
