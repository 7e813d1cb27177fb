#include "trial/ik_tasks.hpp"

#include <algorithm>
#include <cmath>

#include "common/error.hpp"

namespace rtmsk {

IkTaskBinding bindIkTasks(const Model& model, const std::vector<std::string>& sourceMarkers, const std::string& markerSource,
                          const std::vector<IkTaskSpec>& tasks, bool haveCoordinateFile) {
    IkTaskBinding b;
    const auto findSourceMarker = [&](const std::string& name) {
        const auto it = std::find(sourceMarkers.begin(), sourceMarkers.end(), name);
        return it == sourceMarkers.end() ? -1 : static_cast<int>(it - sourceMarkers.begin());
    };
    auto addMarker = [&](const std::string& name, double weight) {
        const int mm = model.findMarker(name);
        const int sm = findSourceMarker(name);
        if (mm < 0) {
            b.warnings.push_back("IK task for marker '" + name + "' ignored: the model has no such marker");
            return;
        }
        if (sm < 0) {
            b.warnings.push_back("IK task for marker '" + name + "' ignored: " + markerSource + " has no such marker");
            return;
        }
        b.markerTasks.push_back({mm, weight});
        b.sourceMarker.push_back(sm);
    };
    bool anyMarkerTask = false;
    for (const auto& t : tasks) {
        if (t.kind == IkTaskSpec::Kind::Marker) {
            anyMarkerTask = true;
            if (t.apply) addMarker(t.name, t.weight);
            continue;
        }
        if (!t.apply) continue;
        const int c = model.findCoordinate(t.name);
        if (c < 0) throw Error("IK coordinate task '" + t.name + "': the model has no such coordinate");
        if (t.valueType == IkTaskSpec::ValueType::FromFile && !haveCoordinateFile)
            throw Error("IK coordinate task '" + t.name + "' takes its value from_file, but no coordinate_file is given");
        b.coordinateTasks.push_back({c, t.weight});
        b.coordinateTaskSpecs.push_back(t);
    }
    if (!anyMarkerTask)
        for (const auto& m : model.markers)
            if (findSourceMarker(m.name) >= 0) addMarker(m.name, 1.0);
    if (b.markerTasks.empty())
        throw Error("no marker is both in the model (" + model.sourceFile + ") and in " + markerSource +
                    " with an applied IK task: check that the marker set matches the model");
    return b;
}

int getDefaultMinMarkers(int markerTasks) { return std::max(3, (markerTasks + 1) / 2); }

std::vector<std::string> getMarkerErrorLabels() {
    return {"total_squared_error", "marker_error_RMS", "marker_error_max", "converged", "markers_used", "markers_rejected", "valid", "markers_filled"};
}

void fillMarkerErrorRow(double totalSquaredError, double rmsError, double maxError, bool converged, int markersUsed, int markersRejected,
                        bool valid, int markersFilled, double out[kMarkerErrorValues]) {
    const auto orZero = [](double v) { return std::isfinite(v) ? v : 0.0; };
    const double row[kMarkerErrorValues] = {orZero(totalSquaredError), orZero(rmsError), orZero(maxError), converged ? 1.0 : 0.0,
                                            static_cast<double>(markersUsed), static_cast<double>(markersRejected), valid ? 1.0 : 0.0,
                                            static_cast<double>(markersFilled)};
    std::copy(row, row + kMarkerErrorValues, out);
}

}  // namespace rtmsk
