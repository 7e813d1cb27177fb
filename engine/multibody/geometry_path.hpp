#pragma once
// Path geometry of the model's muscles, ligaments and path springs: where
// each path point is and which are active in a pose, and the length of the
// straight-line path through them. Wrapping over wrap objects is not yet
// computed (GeometryPath::wrapCount says where it would matter).
#include <Eigen/Core>

#include "multibody/kinematics.hpp"
#include "multibody/model.hpp"

namespace rtmsk {

// OpenSim's ConditionalPathPoint counts a coordinate this close outside its
// range as inside it.
inline constexpr double kConditionalRangeSlack = 1e-5;

bool isPathPointActive(const PathPoint& point, const Eigen::VectorXd& q);
// The point in its body's frame.
Eigen::Vector3d calcPathPointLocationInBody(const PathPoint& point, const Eigen::VectorXd& q);
// Sum of the distances between consecutive active points; data must hold the
// body poses for q (calcPositionKinematics).
double calcStraightPathLength(const GeometryPath& path, const KinematicsData& data, const Eigen::VectorXd& q);

}  // namespace rtmsk
