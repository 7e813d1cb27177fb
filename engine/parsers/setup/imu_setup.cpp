#include "parsers/setup/imu_setup.hpp"

#include <filesystem>

#include "common/error.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk {

using tinyxml2::XMLElement;
namespace fs = std::filesystem;

namespace {

Eigen::Vector3d readRotations(const xml::Source& src, const XMLElement* tool) {
    return xml::childVec3(src, tool, "sensor_to_opensim_rotations", Eigen::Vector3d::Zero());
}

}  // namespace

ImuPlacerSetup readImuPlacerSetup(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* tool = &xml::loadToolElement(doc, path, "IMUPlacer", "an IMU placer setup file");
    const xml::Source src{path};
    const fs::path base = fs::absolute(fs::path(path)).parent_path();
    ImuPlacerSetup s;
    s.setupFile = path;
    s.modelFile = xml::resolveFile(base, xml::childText(tool, "model_file"));
    s.orientationsFile = xml::resolveFile(base, xml::childText(tool, "orientation_file_for_calibration"));
    s.outputModelFile = xml::resolveFile(base, xml::childText(tool, "output_model_file"));
    s.baseImuLabel = xml::childText(tool, "base_imu_label");
    s.baseHeadingAxis = xml::childText(tool, "base_heading_axis");
    s.sensorToOpenSim = readRotations(src, tool);
    if (s.orientationsFile.empty()) throw xml::errorAt(src, tool, "<orientation_file_for_calibration> is empty");
    if (!s.baseHeadingAxis.empty()) {
        std::string axis = s.baseHeadingAxis;
        if (axis.front() == '-' || axis.front() == '+') axis.erase(0, 1);
        if (axis != "x" && axis != "y" && axis != "z" && axis != "X" && axis != "Y" && axis != "Z")
            throw xml::errorAt(src, xml::child(tool, "base_heading_axis"), "<base_heading_axis> is '" + s.baseHeadingAxis + "'; use x, y or z, optionally signed");
    }
    return s;
}

ImuIkSetup readImuIkSetup(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* tool = &xml::loadToolElement(doc, path, "IMUInverseKinematicsTool", "an IMU IK setup file");
    const xml::Source src{path};
    const fs::path base = fs::absolute(fs::path(path)).parent_path();
    ImuIkSetup s;
    s.setupFile = path;
    s.modelFile = xml::resolveFile(base, xml::childText(tool, "model_file"));
    s.orientationsFile = xml::resolveFile(base, xml::childText(tool, "orientations_file"));
    const std::string results = xml::childText(tool, "results_directory");
    s.resultsDirectory = xml::resolveFile(base, results.empty() ? "." : results);
    s.outputMotionFile = xml::childText(tool, "output_motion_file");
    if (const auto* tr = xml::child(tool, "time_range"); tr && !xml::text(tr).empty()) {
        const auto v = xml::doubles(src, tr);
        if (v.size() != 2) throw xml::errorAt(src, tr, "<time_range> needs two times");
        s.timeRange = std::pair{std::min(v[0], v[1]), std::max(v[0], v[1])};
    }
    s.accuracy = xml::childNumber(src, tool, "accuracy", 1e-5);
    if (!(s.accuracy > 0)) throw xml::errorAt(src, xml::child(tool, "accuracy"), "<accuracy> must be positive");
    s.reportErrors = xml::boolean(src, xml::child(tool, "report_errors"), true);
    s.sensorToOpenSim = readRotations(src, tool);
    const auto* set = xml::child(xml::child(tool, "orientation_weights"), "OrientationWeightSet");
    const auto* objs = xml::child(set ? set : xml::child(tool, "orientation_weights"), "objects");
    for (const XMLElement* w = objs ? objs->FirstChildElement("OrientationWeight") : nullptr; w; w = w->NextSiblingElement("OrientationWeight")) {
        const double weight = xml::childNumber(src, w, "weight", 1.0);
        if (!(weight >= 0)) throw xml::errorAt(src, w, "orientation weight of '" + xml::name(w) + "' must not be negative");
        s.weights.emplace_back(xml::name(w), weight);
    }
    if (s.orientationsFile.empty()) throw xml::errorAt(src, tool, "<orientations_file> is empty");
    return s;
}

bool isImuIkSetup(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement& root = xml::loadDocument(doc, path);
    return std::string(root.Name()) == "IMUInverseKinematicsTool" || root.FirstChildElement("IMUInverseKinematicsTool");
}

}  // namespace rtmsk
