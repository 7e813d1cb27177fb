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

namespace {

// The active points' ground positions, visited in path order.
template <class Fn>
void forEachActivePoint(const GeometryPath& path, const KinematicsData& data, const Eigen::VectorXd& q, Fn&& fn) {
    for (const PathPoint& p : path.points)
        if (isPathPointActive(p, q)) fn(p, data.X_GB[static_cast<std::size_t>(p.body)] * calcPathPointLocationInBody(p, q));
}

}  // namespace

double calcStraightPathLength(const GeometryPath& path, const KinematicsData& data, const Eigen::VectorXd& q) {
    double length = 0;
    bool havePrevious = false;
    Eigen::Vector3d previous;
    forEachActivePoint(path, data, q, [&](const PathPoint&, const Eigen::Vector3d& x) {
        if (havePrevious) length += (x - previous).norm();
        previous = x;
        havePrevious = true;
    });
    return length;
}

double calcPathLengthAndMomentArms(const Model& model, const GeometryPath& path, const KinematicsData& data, const Eigen::VectorXd& q,
                                   Eigen::Ref<Eigen::VectorXd> momentArms) {
    momentArms.setZero();
    // dL/dx_i = e_(i-1) - e_i for the unit vectors e of the segments into and
    // out of point i, so each point adds (e_(i-1) - e_i) . dx_i/dq. Done one
    // point behind, once the segment out of it is known.
    const PathPoint* previous = nullptr;
    Eigen::Vector3d previousX = Eigen::Vector3d::Zero(), previousIn = Eigen::Vector3d::Zero();
    double length = 0;
    auto addPoint = [&](const PathPoint& p, const Eigen::Vector3d& x, const Eigen::Vector3d& dLdx) {
        model.forEachCoordinateMoving(p.body, [&](int c) { momentArms[c] -= dLdx.dot(calcStationRate(data, c, x)); });
        if (p.kind != PathPoint::Kind::Moving) return;
        const Eigen::Matrix3d R = data.X_GB[static_cast<std::size_t>(p.body)].R * p.X_BF.R;
        for (int k = 0; k < 3; ++k) {
            const int c = p.locationCoordinate[k];
            if (c >= 0) momentArms[c] -= dLdx.dot(R.col(k)) * p.locationFunction[k].calc(q[c]).df;
        }
    };
    forEachActivePoint(path, data, q, [&](const PathPoint& p, const Eigen::Vector3d& x) {
        if (previous) {
            const Eigen::Vector3d d = x - previousX;
            const double segment = d.norm();
            const Eigen::Vector3d out = segment > 0 ? Eigen::Vector3d(d / segment) : Eigen::Vector3d::Zero();
            length += segment;
            addPoint(*previous, previousX, previousIn - out);
            previousIn = out;
        }
        previous = &p;
        previousX = x;
    });
    if (previous) addPoint(*previous, previousX, previousIn);
    return length;
}

}  // namespace rtmsk
