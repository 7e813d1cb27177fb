#include "parsers/setup/analyze_setup.hpp"

#include <cmath>
#include <filesystem>

#include "common/error.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk {

using tinyxml2::XMLElement;
namespace fs = std::filesystem;

namespace {

// The tool's common part, the AnalysisSet listed, and the analysis of `type`
// that is on (its element, or null when there is none and `type` is given).
const XMLElement* readToolInto(const XMLElement* tool, const std::string& path, AnalyzeToolSetup& s, const char* type) {
    const xml::Source src{path};
    const fs::path base = fs::absolute(fs::path(path)).parent_path();
    s.setupFile = path;
    s.toolName = xml::name(tool);
    s.modelFile = xml::resolveFile(base, xml::childText(tool, "model_file"));
    for (const auto& f : text::splitWhitespace(xml::childText(tool, "force_set_files")))
        if (const std::string file = xml::resolveFile(base, f); !file.empty()) s.forceSetFiles.push_back(file);
    s.replaceForceSet = xml::boolean(src, xml::child(tool, "replace_force_set"), false);
    s.resultsDirectory = xml::resolveFile(base, xml::childText(tool, "results_directory"));
    if (s.resultsDirectory.empty()) s.resultsDirectory = base.lexically_normal().string();
    s.coordinatesFile = xml::resolveFile(base, xml::childText(tool, "coordinates_file"));
    s.statesFile = xml::resolveFile(base, xml::childText(tool, "states_file"));
    s.speedsFile = xml::resolveFile(base, xml::childText(tool, "speeds_file"));
    s.externalLoadsFile = xml::resolveFile(base, xml::childText(tool, "external_loads_file"));
    s.cutoffHz = xml::childNumber(src, tool, "lowpass_cutoff_frequency_for_coordinates", -1.0);
    s.initialTime = xml::childNumber(src, tool, "initial_time", s.initialTime);
    s.finalTime = xml::childNumber(src, tool, "final_time", s.finalTime);
    const XMLElement* chosen = nullptr;
    if (const auto* objs = xml::child(xml::child(tool, "AnalysisSet"), "objects"))
        for (const XMLElement* a = objs->FirstChildElement(); a; a = a->NextSiblingElement()) {
            const AnalysisEntry entry{a->Name(), xml::name(a), xml::boolean(src, xml::child(a, "on"), true), a->GetLineNum()};
            if (type && !chosen && entry.on && entry.type == type) chosen = a;
            s.analyses.push_back(entry);
        }
    if (type && !chosen) throw makeError(path, tool->GetLineNum(), std::string("the AnalysisSet holds no ") + type + " that is on");
    if (chosen) {
        s.startTime = xml::childNumber(src, chosen, "start_time", s.initialTime);
        s.endTime = xml::childNumber(src, chosen, "end_time", s.finalTime);
        s.stepInterval = static_cast<int>(xml::childNumber(src, chosen, "step_interval", 1.0));
        if (s.stepInterval < 1) throw xml::errorAt(src, xml::child(chosen, "step_interval"), "<step_interval> must be at least 1");
    }
    if (s.coordinatesFile.empty() && s.statesFile.empty())
        throw makeError(path, tool->GetLineNum(), "no <coordinates_file> and no <states_file>: the analysis has no motion");
    return chosen;
}

}  // namespace

AnalyzeToolSetup readAnalyzeToolSetup(const std::string& path) {
    tinyxml2::XMLDocument doc;
    AnalyzeToolSetup s;
    readToolInto(&xml::loadToolElement(doc, path, "AnalyzeTool", "an analysis setup file"), path, s, nullptr);
    return s;
}

StaticOptimizationSetup readStaticOptimizationSetup(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* tool = &xml::loadToolElement(doc, path, "AnalyzeTool", "an analysis setup file");
    const xml::Source src{path};
    StaticOptimizationSetup s;
    const XMLElement* so = readToolInto(tool, path, s, "StaticOptimization");
    if (!s.statesFile.empty())
        throw makeError(path, xml::child(tool, "states_file")->GetLineNum(),
                        "a <states_file> is not supported by static optimisation (it needs accelerations); give <coordinates_file>");
    for (const AnalysisEntry& a : s.analyses)
        if (a.on && !(a.type == "StaticOptimization" && a.line == so->GetLineNum())) s.otherAnalyses.push_back(a.type + " '" + a.name + "'");
    s.activationExponent = xml::childNumber(src, so, "activation_exponent", 2.0);
    if (!(s.activationExponent > 1)) throw xml::errorAt(src, xml::child(so, "activation_exponent"), "<activation_exponent> must exceed 1");
    s.useMusclePhysiology = xml::boolean(src, xml::child(so, "use_muscle_physiology"), true);
    s.useModelForceSet = xml::boolean(src, xml::child(so, "use_model_force_set"), true);
    // IPOPT's settings, which ours does not need, must still make sense: a
    // NaN or negative criterion, or no iterations, is a broken setup.
    if (const XMLElement* c = xml::child(so, "optimizer_convergence_criterion"); c && !xml::text(c).empty())
        if (const double v = xml::number(src, c); !(v > 0))
            throw xml::errorAt(src, c, "<optimizer_convergence_criterion> must be a positive number, not " + xml::text(c));
    if (const XMLElement* m = xml::child(so, "optimizer_max_iterations"); m && !xml::text(m).empty())
        if (const double v = xml::number(src, m); !(v >= 1) || v != std::floor(v))
            throw xml::errorAt(src, m, "<optimizer_max_iterations> must be a whole number of at least 1, not " + xml::text(m));
    return s;
}

JointReactionSetup readJointReactionSetup(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* tool = &xml::loadToolElement(doc, path, "AnalyzeTool", "an analysis setup file");
    JointReactionSetup s;
    const XMLElement* jr = readToolInto(tool, path, s, "JointReaction");
    s.analysisName = xml::name(jr);
    if (s.analysisName.empty()) s.analysisName = "JointReaction";
    s.forcesFile = xml::resolveFile(fs::absolute(fs::path(path)).parent_path(), xml::childText(jr, "forces_file"));
    // Empty lists keep OpenSim's defaults (ALL, child, ground).
    const auto list = [&](const char* tag, std::vector<std::string>& out) {
        if (auto v = text::splitWhitespace(xml::childText(jr, tag)); !v.empty()) out = std::move(v);
    };
    list("joint_names", s.jointNames);
    list("apply_on_bodies", s.onBodies);
    list("express_in_frame", s.inFrames);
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
