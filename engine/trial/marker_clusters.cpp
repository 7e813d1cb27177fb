#include "trial/marker_clusters.hpp"

#include <map>

#include "multibody/kinematics.hpp"

namespace rtmsk {

MarkerClusters bindMarkerClusters(const Model& model, const std::vector<std::string>& markerNames) {
    std::map<std::string, int> bodyOf;
    std::map<std::string, Eigen::Vector3d> locationOf;
    for (const Marker& m : model.markers) bodyOf[m.name] = m.body, locationOf[m.name] = m.location;
    std::map<int, std::vector<int>> byBody;  // in body order, so the clusters' order does not depend on the file's
    MarkerClusters out;
    for (std::size_t i = 0; i < markerNames.size(); ++i) {
        const auto it = bodyOf.find(markerNames[i]);
        if (it == bodyOf.end() || it->second <= 0) out.unclustered.push_back(markerNames[i]);  // unknown, or fixed to ground
        else byBody[it->second].push_back(static_cast<int>(i));
    }
    for (const auto& [body, members] : byBody) {
        if (members.size() < 2) {
            out.unclustered.push_back(markerNames[static_cast<std::size_t>(members.front())]);
            continue;
        }
        out.clusters.push_back(members);
        out.bodies.push_back(model.bodies[static_cast<std::size_t>(body)].name);
        ClusterGeometry g;
        g.modelLocations.resize(3, static_cast<Eigen::Index>(members.size()));
        for (std::size_t i = 0; i < members.size(); ++i)
            g.modelLocations.col(static_cast<Eigen::Index>(i)) = locationOf[markerNames[static_cast<std::size_t>(members[i])]];
        out.geometry.push_back(g);
    }
    // The joints whose both bodies have a cluster. The centre is M's origin
    // on the child, and where that lies on the parent at the default pose: a
    // joint that translates (gait2392's knee moves the tibia 0.4 m down the
    // femur through its axes, from F at the femur's origin) has it there, not
    // at F's origin.
    KinematicsData kin(model);
    calcPositionKinematics(model, kin, model.getDefaultQ(), false);
    const auto clusterOf = [&](int body) {
        for (std::size_t k = 0; k < out.bodies.size(); ++k)
            if (out.bodies[k] == model.bodies[static_cast<std::size_t>(body)].name) return static_cast<int>(k);
        return -1;
    };
    // A clustered body's nearest clustered ancestor, through bodies without
    // markers (gait2392's talus between tibia and calcn): the centre is that
    // of the joint leaving the ancestor.
    for (std::size_t k = 0; k < out.bodies.size(); ++k) {
        int body = -1;
        for (std::size_t b = 0; b < model.bodies.size(); ++b)
            if (model.bodies[b].name == out.bodies[k]) body = static_cast<int>(b);
        const Joint* below = &model.joints[static_cast<std::size_t>(model.bodies[static_cast<std::size_t>(body)].joint)];
        while (below->parentBody > 0 && clusterOf(below->parentBody) < 0)
            below = &model.joints[static_cast<std::size_t>(model.bodies[static_cast<std::size_t>(below->parentBody)].joint)];
        if (below->parentBody <= 0) continue;  // the root's cluster, or a chain to ground
        const Eigen::Vector3d centre = kin.X_GB[static_cast<std::size_t>(below->childBody)] * below->X_BM.p;
        out.links.push_back({clusterOf(below->parentBody), static_cast<int>(k), kin.X_GB[static_cast<std::size_t>(below->parentBody)].inverse() * centre,
                             kin.X_GB[static_cast<std::size_t>(body)].inverse() * centre});
    }
    return out;
}

GapFillProblem makeGapFillProblem(const MarkerClusters& clusters, int numMarkers, const GapFillSettings& settings) {
    return GapFillProblem(clusters.clusters, numMarkers, settings, clusters.geometry, clusters.links);
}

}  // namespace rtmsk
