#pragma once
// OpenSim's ScaleTool setup: GenericModelMaker (model, marker set),
// ModelScaler (measurements and manual scales, in scaling_order) and
// MarkerPlacer (static-pose IK, then the model's markers moved onto the
// measured ones). Sets may be inline or in a file named by a file attribute.
#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "parsers/setup/ik_setup.hpp"

namespace rtmsk {

// One measurement: the mean over its marker pairs of (measured distance /
// model distance) scales the listed bodies along the listed axes.
struct MeasurementSpec {
    std::string name;
    bool apply = true;
    std::vector<std::pair<std::string, std::string>> markerPairs;
    std::vector<std::pair<std::string, std::string>> bodyAxes;  // body, axes ("X Y Z", "Y", ...)
};

struct SegmentScale {
    std::string segment;
    Eigen::Vector3d factors = Eigen::Vector3d::Ones();
    bool apply = true;
};

struct ScaleSetup {
    std::string setupFile;
    std::string toolName;  // the scaled model's name
    double mass = -1;      // kg; <= 0: masses are not renormalised
    std::string modelFile, markerSetFile;

    bool scalerApply = true;
    std::vector<std::string> scalingOrder;  // "measurements", "manualScale"
    std::vector<MeasurementSpec> measurements;
    std::vector<SegmentScale> manualScales;
    std::string scalerMarkerFile;
    std::pair<double, double> scalerTimeRange{-1, -1};
    bool preserveMassDistribution = false;
    std::string scaledModelFile, scaleSetFile;  // outputs; "" when not asked for

    bool placerApply = true;
    std::vector<IkTaskSpec> placerTasks;
    std::string placerMarkerFile, placerCoordinateFile;
    std::pair<double, double> placerTimeRange{-1, -1};
    std::string placedModelFile, placedMotionFile, placedMarkerFile;
    double maxMarkerMovement = -1;  // in the marker file's units; < 0: no limit
};

// Files are resolved against the setup's folder, as OpenSim runs the tool from there.
ScaleSetup readScaleSetup(const std::string& path);
// A <ScaleSet> file (manual scales, or the applied scale set OpenSim writes).
std::vector<SegmentScale> readScaleSet(const std::string& path);
void writeScaleSet(const std::string& path, const std::vector<SegmentScale>& scales);

}  // namespace rtmsk
