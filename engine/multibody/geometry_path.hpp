#pragma once
// Path geometry of the model's muscles, ligaments and path springs: where
// each path point is and which are active in a pose, the path over its wrap
// objects as OpenSim's GeometryPath computes it (applyWrapObjects: each
// PathWrap wraps the segment of its range that it lengthens least, or must
// wrap; with two or more, up to 8 passes until the length settles), its
// length and its moment arms.
//
// Moment arm, as OpenSim defines it: the generalized force on a coordinate
// per unit of path tension, r_c = -dL/dq_c, with the other coordinates held.
// It includes what a MovingPathPoint adds by moving on its body (OpenSim's
// GeometryPath applies that as a generalized force too), so a quadriceps
// over the moving patella points of gait2392 gets its full knee moment arm.
// Over a wrap, the tension acts at the tangent points, fixed on the wrap
// object's body for the instant (OpenSim's PathWrapPoints): for a wrap that
// is the shortest path over its surface this is exactly -dL/dq.
#include <Eigen/Core>
#include <vector>

#include "multibody/kinematics.hpp"
#include "multibody/loads.hpp"
#include "multibody/model.hpp"

namespace rtmsk {

// OpenSim's ConditionalPathPoint counts a coordinate this close outside its
// range as inside it.
inline constexpr double kConditionalRangeSlack = 1e-5;
// The most points a path may hold once wrapped (its points and two per
// PathWrap), so that computing it needs no allocation; the loader refuses more.
inline constexpr int kMaxPathStops = 64;

bool isPathPointActive(const PathPoint& point, const Eigen::VectorXd& q);
// The point in its body's frame.
Eigen::Vector3d calcPathPointLocationInBody(const PathPoint& point, const Eigen::VectorXd& q);

// [rt] The path's length in the pose; data must hold the body poses for q
// (calcPositionKinematics). Allocates nothing.
double calcPathLength(const Model& model, const GeometryPath& path, const KinematicsData& data, const Eigen::VectorXd& q);

// [rt] The length, and r_c = -dL/dq_c for every coordinate into momentArms
// (size: the model's coordinates). data must hold the poses and the
// coordinate screws for q (calcPositionKinematics with derivatives).
// Allocates nothing. The lengthening speed is -momentArms.dot(qdot).
double calcPathLengthAndMomentArms(const Model& model, const GeometryPath& path, const KinematicsData& data, const Eigen::VectorXd& q,
                                   Eigen::Ref<Eigen::VectorXd> momentArms);

// [rt] What a tension along the path applies to the skeleton, as OpenSim's
// GeometryPath::addInEquivalentForces has it: at every pair of consecutive
// stops on different bodies, the tension along the segment pulls each body
// toward the other (a point force in ground at each stop, appended to
// `loads`); over a wrap surface, between two tangent points on the wrap
// object's body, nothing. A moving path point also transmits, through its
// motion in its body, a generalized force on the coordinates it moves with
// (added into `mobilityForces`, model coordinates; OpenSim takes only the x
// function's coordinate, here every component's). Together they are
// tension x the moment arms (test_muscle_paths checks it). Allocates nothing
// while `loads` has room (at most 2 per stop: kMaxPathStops).
void addPathTensionLoads(const Model& model, const GeometryPath& path, const KinematicsData& data, const Eigen::VectorXd& q, double tension,
                         std::vector<AppliedLoad>& loads, Eigen::Ref<Eigen::VectorXd> mobilityForces);

}  // namespace rtmsk
