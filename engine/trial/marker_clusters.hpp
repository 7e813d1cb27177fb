#pragma once
// A trial's markers grouped by the body the model fixes them to: the rigid
// clusters gap filling places a missing marker from (algorithm/gap_fill.hpp).
#include <string>
#include <vector>

#include "algorithm/gap_fill.hpp"
#include "multibody/model.hpp"

namespace rtmsk {

struct MarkerClusters {
    std::vector<std::vector<int>> clusters;  // per body with two or more of the markers: their indices in `markerNames`
    std::vector<std::string> bodies;         // each cluster's body
    std::vector<std::string> unclustered;    // markers the model does not have, or alone on their body: never filled from a cluster
    std::vector<ClusterGeometry> geometry;   // per cluster: where the model puts its markers on the body
    std::vector<ClusterLink> links;          // the joints between two clusters' bodies, with their centres in each
};

// markerNames: the trial's (a TRC's, a C3D's, a driver's in task order).
MarkerClusters bindMarkerClusters(const Model& model, const std::vector<std::string>& markerNames);
// The filler's problem for those clusters, with their geometry and joints.
GapFillProblem makeGapFillProblem(const MarkerClusters& clusters, int numMarkers, const GapFillSettings& settings);

}  // namespace rtmsk
