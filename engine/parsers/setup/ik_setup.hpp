#pragma once
// OpenSim's IK task set and IK tool setup files.
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace tinyxml2 {
class XMLElement;
}

namespace rtmsk {

struct IkTaskSpec {
    enum class Kind { Marker, Coordinate };
    Kind kind = Kind::Marker;
    std::string name;
    bool apply = true;
    double weight = 1;
    // Coordinate tasks only: where the target comes from.
    enum class ValueType { DefaultValue, ManualValue, FromFile };
    ValueType valueType = ValueType::DefaultValue;
    double manualValue = 0;
};

std::vector<IkTaskSpec> readIkTaskSet(const std::string& path);
// An <IKTaskSet> element inside another setup (the ScaleTool's MarkerPlacer).
std::vector<IkTaskSpec> readIkTaskSetElement(const std::string& fileForMessages, const tinyxml2::XMLElement* set);

struct IkSetup {
    std::string setupFile;
    std::string toolName;    // the tool's name attribute: prefix of the report files
    std::string modelFile;   // resolved against the setup's folder
    std::string markerFile;
    std::string coordinateFile;
    std::string outputMotionFile;   // relative to the setup's folder, as OpenSim resolves it
    std::string resultsDirectory;   // likewise; <toolName>_ik_marker_errors.sto etc. go here (created when missing)
    double accuracy = 1e-5;
    double constraintWeight = std::numeric_limits<double>::infinity();
    std::optional<std::pair<double, double>> timeRange;
    bool reportErrors = true;
    bool reportMarkerLocations = false;
    std::vector<IkTaskSpec> tasks;
};

IkSetup readIkSetup(const std::string& path);

}  // namespace rtmsk
