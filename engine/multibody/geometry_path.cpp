#include "multibody/geometry_path.hpp"

namespace rtmsk {

bool isPathPointActive(const PathPoint& point, const Eigen::VectorXd& q) {
    if (point.kind != PathPoint::Kind::Conditional) return true;
    const double value = q[point.rangeCoordinate];
    return value >= point.rangeMin - kConditionalRangeSlack && value <= point.rangeMax + kConditionalRangeSlack;
}

Eigen::Vector3d calcPathPointLocationInBody(const PathPoint& point, const Eigen::VectorXd& q) {
    Eigen::Vector3d inFrame = point.location;
    if (point.kind == PathPoint::Kind::Moving)
        for (int k = 0; k < 3; ++k) {
            const int c = point.locationCoordinate[k];
            inFrame[k] = point.locationFunction[k].calcValue(c >= 0 ? q[c] : 0.0);
        }
    return point.X_BF * inFrame;
}

double calcStraightPathLength(const GeometryPath& path, const KinematicsData& data, const Eigen::VectorXd& q) {
    double length = 0;
    bool havePrevious = false;
    Eigen::Vector3d previous;
    for (const PathPoint& p : path.points) {
        if (!isPathPointActive(p, q)) continue;
        const Eigen::Vector3d x = data.X_GB[static_cast<std::size_t>(p.body)] * calcPathPointLocationInBody(p, q);
        if (havePrevious) length += (x - previous).norm();
        previous = x;
        havePrevious = true;
    }
    return length;
}

}  // namespace rtmsk
