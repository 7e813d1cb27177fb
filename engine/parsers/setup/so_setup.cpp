#include "parsers/setup/so_setup.hpp"

#include <filesystem>

#include "common/error.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk {

using tinyxml2::XMLElement;
namespace fs = std::filesystem;

StaticOptimizationSetup readStaticOptimizationSetup(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* root = &xml::loadDocument(doc, path);
    const XMLElement* tool = std::string(root->Name()) == "AnalyzeTool" ? root : root->FirstChildElement("AnalyzeTool");
    if (!tool) throw makeError(path, root->GetLineNum(), "no <AnalyzeTool> element: not an analysis setup file");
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
    s.startTime = xml::childNumber(src, so, "start_time", s.initialTime);
    s.endTime = xml::childNumber(src, so, "end_time", s.finalTime);
    s.stepInterval = static_cast<int>(xml::childNumber(src, so, "step_interval", 1.0));
    if (s.stepInterval < 1) throw xml::errorAt(src, xml::child(so, "step_interval"), "<step_interval> must be at least 1");
    s.activationExponent = xml::childNumber(src, so, "activation_exponent", 2.0);
    if (!(s.activationExponent > 1)) throw xml::errorAt(src, xml::child(so, "activation_exponent"), "<activation_exponent> must exceed 1");
    s.useMusclePhysiology = xml::boolean(src, xml::child(so, "use_muscle_physiology"), true);
    s.useModelForceSet = xml::boolean(src, xml::child(so, "use_model_force_set"), true);
    s.convergenceCriterion = xml::childNumber(src, so, "optimizer_convergence_criterion", 1e-4);
    s.maxIterations = static_cast<int>(xml::childNumber(src, so, "optimizer_max_iterations", 100.0));
    if (s.modelFile.empty()) throw makeError(path, tool->GetLineNum(), "no <model_file>");
    if (s.coordinatesFile.empty()) throw makeError(path, tool->GetLineNum(), "no <coordinates_file>");
    return s;
}

std::vector<CoordinateActuatorSpec> readCoordinateActuators(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* root = &xml::loadDocument(doc, path);
    const xml::Source src{path};
    const XMLElement* set = root;
    if (std::string(set->Name()) == "OpenSimDocument") set = set->FirstChildElement();
    if (set && std::string(set->Name()) == "Model") set = set->FirstChildElement("ForceSet");
    if (!set || std::string(set->Name()) != "ForceSet") throw makeError(path, root->GetLineNum(), "no <ForceSet> element");
    std::vector<CoordinateActuatorSpec> out;
    const XMLElement* objs = set->FirstChildElement("objects");
    for (const XMLElement* f = objs ? objs->FirstChildElement() : nullptr; f; f = f->NextSiblingElement()) {
        const std::string type = f->Name();
        if (type == "PointActuator" || type == "TorqueActuator" || type == "PathActuator")
            throw xml::errorAt(src, f, type + " '" + xml::name(f) + "' is not supported by static optimisation yet (CoordinateActuator is)");
        if (type != "CoordinateActuator") continue;
        if (xml::boolean(src, xml::child(f, "isDisabled"), false) || !xml::boolean(src, xml::child(f, "appliesForce"), true)) continue;
        CoordinateActuatorSpec a;
        a.name = xml::name(f);
        a.coordinate = xml::lastPathComponent(xml::childText(f, "coordinate"));
        if (a.coordinate.empty()) a.coordinate = xml::lastPathComponent(xml::childText(f, "socket_coordinate"));
        a.optimalForce = xml::childNumber(src, f, "optimal_force", 1.0);
        if (const auto* e = xml::child(f, "min_control"); e && !xml::text(e).empty()) a.minControl = xml::number(src, e, xml::NonFinite::InfinityAllowed);
        if (const auto* e = xml::child(f, "max_control"); e && !xml::text(e).empty()) a.maxControl = xml::number(src, e, xml::NonFinite::InfinityAllowed);
        out.push_back(a);
    }
    return out;
}

}  // namespace rtmsk
