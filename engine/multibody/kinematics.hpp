#pragma once
// Position kinematics of a Model: body poses, marker locations and their
// analytic Jacobians. Works on a caller-owned KinematicsData (the Data half of
// Pinocchio's Model/Data split), so many workers share one Model.
#include <Eigen/Core>
#include <vector>

#include "common/check.hpp"
#include "multibody/model.hpp"

namespace rtmsk {

struct KinematicsData {
    explicit KinematicsData(const Model& model);

    std::vector<Transform> X_GB;  // each body's pose in ground
    // How each coordinate moves the bodies it drives, as an instantaneous screw
    // in ground: a point x on such a body moves by
    //   dx/dq_c = axis_c x (x - origin_c) + linear_c.
    Eigen::Matrix3Xd axis, origin, linear;
    // Per transform axis of every joint (axisStart[j] + i for joint j's axis
    // i), for second derivatives (IK's Newton step): its direction in ground
    // (a rotation's after the joint's earlier rotations) and its function's
    // slope and curvature in its coordinate. Zero where the axis is constant.
    struct AxisRate {
        Eigen::Vector3d direction = Eigen::Vector3d::Zero();
        double df = 0, ddf = 0;
    };
    std::vector<int> axisStart;
    std::vector<AxisRate> axisRate;
    bool recordAxisRates = false;  // axisRate is filled (with derivatives) only when asked: most callers never read it
};

// Fills X_GB; with withDerivatives also the per-coordinate screws for Jacobians
// (and the per-axis rates where data.recordAxisRates).
void calcPositionKinematics(const Model& model, KinematicsData& data, const Eigen::VectorXd& q, bool withDerivatives);
// The same over some joints only: `joints` in model.jointOrder's order, each
// joint's parent body's own joint listed too. The other bodies keep their
// poses and their coordinates' screws read zero (a solver that needs no pose
// of a body nothing observes skips its joint; see IkProblem).
void calcPositionKinematics(const Model& model, KinematicsData& data, const Eigen::VectorXd& q, bool withDerivatives,
                            const std::vector<int>& joints);

inline Eigen::Vector3d calcMarkerLocation(const Model& model, const KinematicsData& data, int marker) {
    const Marker& m = model.markers[marker];
    return data.X_GB[m.body] * m.location;
}

// d(point)/dq_c for a point (given in ground) on a body coordinate c moves.
inline Eigen::Vector3d calcStationRate(const KinematicsData& data, int c, const Eigen::Vector3d& pointG) {
    return data.axis.col(c).cross(pointG - data.origin.col(c)) + data.linear.col(c);
}

// d(point)/dq for a point fixed on `body`, given in ground; writes only the
// columns of the coordinates that move the body (others are left untouched).
template <class Derived>
void calcStationJacobian(const Model& model, const KinematicsData& data, int body, const Eigen::Vector3d& pointG,
                         Eigen::MatrixBase<Derived>& J) {
    checkSize("calcStationJacobian", "J (columns)", J.cols(), model.getNumCoordinates());
    checkSize("calcStationJacobian", "J (rows)", J.rows(), 3);
    model.forEachCoordinateMoving(body, [&](int c) { J.col(c) = calcStationRate(data, c, pointG); });
}

}  // namespace rtmsk
