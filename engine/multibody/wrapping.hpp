#pragma once
// One straight path segment over one wrap object, as OpenSim's wrap objects
// compute it (WrapSphere, WrapCylinder, WrapEllipsoid, WrapTorus::wrapLine): whether the
// segment wraps, its two tangent points and the length over the surface
// between them. Everything is in the wrap object's own frame W.
//
// These are OpenSim's algorithms, not exact geodesics, and deliberately so:
// the point is to give the lengths and moment arms OpenSim gives. So the
// cylinder's tangent points are those of its plane-intersection construction
// (slid to tangency only when a path has more than one wrap, as OpenSim
// does), and the ellipsoid's path is the 1 mm polyline in its wrapping plane,
// found by the "fan" or "Frans" technique. Where OpenSim is plainly wrong we
// are not: a sphere's far-side wrap has a positive length here (OpenSim 4.5
// returns its negative), and a torus whose cylinder misses reports no wrap
// (OpenSim reports a wrap with the previous frame's tangent points). Its
// nearest point on the centre circle is the root OpenSim's MINPACK call
// looks for, found by Newton's method to 1e-12 rather than to MINPACK's 1e-4.
//
// OpenSim's wrap objects also read the previous frame's wrap (PathWrap's
// previousWrap), but only where an iteration failed to converge, and then
// from uninitialised or stale values; we start every frame fresh, so a pose
// gives one path whatever came before it.
#include <Eigen/Core>

#include "multibody/model.hpp"

namespace rtmsk {

// OpenSim's WrapObject::WrapAction, in its order.
enum class WrapOutcome { NoWrap, InsideRadius, Wrapped, MandatoryWrap };

struct SegmentWrap {
    Eigen::Vector3d r1 = Eigen::Vector3d::Zero(), r2 = Eigen::Vector3d::Zero();  // tangent points, in W
    double surfaceLength = 0;  // from r1 to r2 over the surface
};

// [rt] Wraps p1 -> p2 (in W) over `object`. `onlyWrapOfPath` is OpenSim's
// singleWrap: the path has this one PathWrap. Allocates nothing.
WrapOutcome calcSegmentWrap(const WrapObject& object, PathWrap::Method method, bool onlyWrapOfPath, const Eigen::Vector3d& p1,
                            const Eigen::Vector3d& p2, SegmentWrap& result);

}  // namespace rtmsk
