#include "multibody/wrapping.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

namespace rtmsk {

namespace {

using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
// OpenSim's SimmMacros EQUAL_WITHIN_ERROR.
constexpr double kRoundoff = 2e-13;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

int signOf(double x) { return x >= 0 ? 1 : -1; }

double normalizeOrZero(Vector3d& v) {
    const double n = v.norm();
    if (n == 0) v.setZero(); else v /= n;
    return n;
}

Vector3d unitOrZero(Vector3d v) {
    normalizeOrZero(v);
    return v;
}

// The point of the line through linePt along `direction` closest to pt.
Vector3d closestPointOnLine(const Vector3d& pt, const Vector3d& linePt, const Vector3d& direction) {
    const Vector3d u = unitOrZero(direction);
    return linePt + (pt - linePt).dot(u) * u;
}

double distanceSquaredToLine(const Vector3d& pt, const Vector3d& linePt, const Vector3d& direction) {
    return (pt - closestPointOnLine(pt, linePt, direction)).squaredNorm();
}

// The closest points of lines p1p2 and p3p4, and their parameters along each
// (0 at p1 / p3, 1 at p2 / p4); false (and NaN) when they are parallel.
bool intersectLines(const Vector3d& p1, const Vector3d& p2, const Vector3d& p3, const Vector3d& p4, Vector3d& near1, double& s,
                    Vector3d& near2, double& t) {
    Vector3d v1 = p2 - p1, v2 = p4 - p3;
    const double mag1 = normalizeOrZero(v1), mag2 = normalizeOrZero(v2);
    const Vector3d cross = v1.cross(v2);
    const double denom = cross.squaredNorm();
    if (std::abs(denom) <= kRoundoff) {
        s = t = kNaN;
        near1 = near2 = Vector3d::Constant(kNaN);
        return false;
    }
    const Vector3d d = p3 - p1;
    t = d.dot(v1.cross(cross)) / denom;
    near2 = p3 + t * v2;
    s = d.dot(v2.cross(cross)) / denom;
    near1 = p1 + s * v1;
    s /= mag1;
    t /= mag2;
    return true;
}

// Where segment pt1pt2 crosses the plane n.x + d = 0, if it does.
bool intersectSegmentPlane(const Vector3d& pt1, const Vector3d& pt2, const Vector3d& n, double d, Vector3d& at) {
    constexpr double kLineEpsilon = 1e-5;
    const Vector3d v = pt2 - pt1;
    const double dot = v.dot(n);
    if (std::abs(dot) < kLineEpsilon) return false;
    const double t = (-d - n.dot(pt1)) / dot;
    if (t < -kLineEpsilon || t > 1 + kLineEpsilon) return false;
    at = pt1 + t * v;
    return true;
}

// ---------------------------------------------------------------- sphere ---

WrapOutcome wrapSphere(const WrapObject& w, const Vector3d& p1, const Vector3d& p2, SegmentWrap& out) {
    const double r = w.radius;
    if (p1.norm() < r || p2.norm() < r) return WrapOutcome::InsideRadius;
    // The line p2 + l (p1 - p2) meets the sphere at two l within (0, 1).
    const Vector3d ri = p1 - p2, mp = -p2;
    const double a = ri.dot(ri), b = -2 * mp.dot(ri), c = mp.dot(mp) - r * r, disc = b * b - 4 * a * c;
    if (disc < 0) return WrapOutcome::NoWrap;
    const double l1 = (-b + std::sqrt(disc)) / (2 * a), l2 = (-b - std::sqrt(disc)) / (2 * a);
    if (!(0 < l1 && l1 < 1) || !(0 < l2 && l2 < 1) || l1 < l2) return WrapOutcome::NoWrap;
    const Vector3d p1p2 = unitOrZero(ri);
    const Vector3d hp2 = p1p2.cross(unitOrZero(p2));
    // A line through the centre leaves the wrapping plane undetermined.
    if (hp2.norm() < 1e-5) return WrapOutcome::NoWrap;
    const Vector3d n = unitOrZero(hp2);
    // The two tangent points from each end, in the plane of the ends and the centre.
    auto tangents = [&](const Vector3d& p, Vector3d& ta, Vector3d& tb) {
        const Vector3d y = unitOrZero(-p), z = n.cross(y);
        const double dist = p.norm(), alpha = std::asin(r / dist), reach = dist * std::cos(alpha);
        ta = p + (y * std::cos(alpha) - z * std::sin(alpha)) * reach;
        tb = p + (y * std::cos(alpha) + z * std::sin(alpha)) * reach;
    };
    Vector3d r1a, r1b, r2a, r2b;
    tangents(p1, r1a, r1b);
    tangents(p2, r2a, r2b);
    const Vector3d r1am = unitOrZero(r1a), r1bm = unitOrZero(r1b), r2am = unitOrZero(r2a), r2bm = unitOrZero(r2b);
    // The pair closest together is the short way round; the other pair is the long way.
    const double j1 = r1am.dot(r2am), j2 = r1am.dot(r2bm), j3 = r1bm.dot(r2am), j4 = r1bm.dot(r2bm);
    Vector3d other1, other2;
    if (j1 > j2 && j1 > j3 && j1 > j4) { out.r1 = r1a; out.r2 = r2a; other1 = r1b; other2 = r2b; }
    else if (j2 > j3 && j2 > j4)       { out.r1 = r1a; out.r2 = r2b; other1 = r1b; other2 = r2a; }
    else if (j3 > j4)                  { out.r1 = r1b; out.r2 = r2a; other1 = r1a; other2 = r2b; }
    else                               { out.r1 = r1b; out.r2 = r2b; other1 = r1a; other2 = r2a; }
    WrapOutcome outcome = WrapOutcome::Wrapped;
    bool farSide = false;
    if (w.wrapSign != 0) {
        const int axis = w.wrapAxis, sign = w.wrapSign;
        if (signOf(p1[axis]) == sign || signOf(p2[axis]) == sign) {
            const Vector3d mm = closestPointOnLine(Vector3d::Zero(), p1, p1p2);
            // OpenSim's parameter along the unit direction p2 -> p1: metres, not a fraction of the segment.
            const double tt = -(mm - p1).dot(p1p2);
            if (mm.squaredNorm() < r * r && tt > 0 && tt < 1) outcome = WrapOutcome::MandatoryWrap;
            else if (signOf(p1[axis]) != signOf(p2[axis]) && signOf(mm[axis]) != sign) outcome = WrapOutcome::Wrapped;
            else return WrapOutcome::NoWrap;
        }
        if (signOf(p1[axis]) != sign || signOf(p2[axis]) != sign) {
            Vector3d wrapAxis = Vector3d::Zero();
            wrapAxis[axis] = sign;
            const Vector3d towardCentre = unitOrZero(-p1 - p2);
            if (r1am.dot(towardCentre) > r1bm.dot(towardCentre)) { out.r1 = r1a; other1 = r1b; } else { out.r1 = r1b; other1 = r1a; }
            if (r2am.dot(towardCentre) > r2bm.dot(towardCentre)) { out.r2 = r2a; other2 = r2b; } else { out.r2 = r2b; other2 = r2a; }
            if (unitOrZero((out.r1 - p1) + (out.r2 - p2)).dot(wrapAxis) < 0) {
                out.r1 = other1;
                out.r2 = other2;
            }
            farSide = (out.r1 + out.r2).dot((out.r1 - p1) + (out.r2 - p2)) < 0;
        }
    }
    double angle = std::acos(std::clamp(unitOrZero(out.r1).dot(unitOrZero(out.r2)), -1.0, 1.0));
    if (farSide) angle = 2 * kPi - angle;
    out.surfaceLength = r * angle;
    return outcome;
}

// -------------------------------------------------------------- cylinder ---
// The cylinder's axis is W's z, centred on z = 0.

const Vector3d kAxisPoint{0, 0, -1}, kAxis{0, 0, 1};

// Slides r1 along the cylinder's axis until pt1 -> r1 meets the surface path
// (towards w1) within 0.1 degrees of tangency; true if it moved.
bool adjustTangentPoint(const Vector3d& pt1, Vector3d& r1, const Vector3d& w1) {
    constexpr double kTangency = 0.1 * kPi / 180;
    const double alpha = std::acos(std::clamp(unitOrZero(r1 - pt1).dot(kAxis), -1.0, 1.0));
    const double omega = std::acos(std::clamp(unitOrZero(w1 - r1).dot(kAxis), -1.0, 1.0));
    if (std::abs(alpha - omega) <= kTangency) return false;
    const Vector3d p1a = closestPointOnLine(pt1, r1, kAxis), w1a = closestPointOnLine(w1, r1, kAxis);
    Vector3d nearChord, nearEdge;
    double s, t;
    if (!intersectLines(pt1, w1, p1a, w1a, nearChord, s, nearEdge, t)) return false;
    r1 += 1.5 * (nearEdge - r1);
    return true;
}

// OpenSim's _make_spiral_path: the helix from r1 to r2 (the long way round if
// longWrap), with r1 and r2 slid to tangency when the path wraps more than once.
void makeSpiralPath(const WrapObject& w, const Vector3d& p1, const Vector3d& p2, bool longWrap, bool onlyWrapOfPath, SegmentWrap& out) {
    constexpr int kMaxIterations = 100;
    const double radius = w.radius, sense = longWrap ? -1.0 : 1.0;
    for (int iterations = 0;; ++iterations) {
        const Vector3d r1a = closestPointOnLine(out.r1, kAxisPoint, kAxis), r2a = closestPointOnLine(out.r2, kAxisPoint, kAxis);
        const Vector3d axial = r2a - r1a;
        const Vector3d uu = (out.r1 - r1a) / radius, vv0 = (out.r2 - r2a) / radius;
        double theta = std::acos(std::clamp(uu.dot(vv0) / (uu.norm() * vv0.norm()), -1.0, 1.0));
        if (longWrap) theta = 2 * kPi - theta;
        const double arc = radius * theta;
        out.surfaceLength = std::sqrt(arc * arc + axial.squaredNorm());
        if (onlyWrapOfPath || iterations >= kMaxIterations) return;
        const Vector3d ax = unitOrZero(uu.cross(vv0)), vv = ax.cross(uu);
        auto spiralPoint = [&](double t) {
            const double angle = sense * t * theta;
            return Vector3d(r1a + radius * (std::cos(angle) * uu + std::sin(angle) * vv) + t * axial);
        };
        const int segments = std::max(1, static_cast<int>(out.surfaceLength / 0.002));
        if (segments < 2) return;  // OpenSim adjusts at the second sample only
        const double t = 1.0 / segments;
        const bool moved1 = adjustTangentPoint(p1, out.r1, spiralPoint(t));
        const bool moved2 = adjustTangentPoint(p2, out.r2, spiralPoint(1 - t));
        if (!moved1 && !moved2) return;
    }
}

WrapOutcome wrapCylinder(const WrapObject& w, bool onlyWrapOfPath, const Vector3d& p1, const Vector3d& p2, SegmentWrap& out) {
    const double radius = w.radius, r2 = radius * radius;
    const bool constrained = w.wrapSign != 0;
    const int axis = w.wrapAxis, sign = w.wrapSign;
    if (distanceSquaredToLine(p1, kAxisPoint, kAxis) < r2 || distanceSquaredToLine(p2, kAxisPoint, kAxis) < r2) return WrapOutcome::InsideRadius;

    Vector3d near12, near00;
    double t12, t00;
    intersectLines(p1, p2, Vector3d(0, 0, -0.5 * w.length), Vector3d(0, 0, 0.5 * w.length), near12, t12, near00, t00);
    const bool crosses = (near12 - near00).squaredNorm() < r2 && t12 > 0 && t12 < 1;
    WrapOutcome outcome = WrapOutcome::Wrapped;
    if (!constrained) {
        if (!crosses) return WrapOutcome::NoWrap;
        outcome = WrapOutcome::MandatoryWrap;
    }

    // Each end's two tangent lines touch the cylinder at r?a and r?b.
    const Vector3d p11 = closestPointOnLine(p1, kAxisPoint, kAxis), p22 = closestPointOnLine(p2, kAxisPoint, kAxis);
    auto tangents = [&](const Vector3d& p, const Vector3d& onAxis, double& distance, Vector3d& ta, Vector3d& tb) {
        Vector3d v = p - onAxis;
        distance = normalizeOrZero(v);
        const double along = radius * (radius / distance);
        const Vector3d foot = onAxis + along * v, across = kAxis.cross(v);
        const double half = std::sqrt(r2 - along * along);
        ta = foot + half * across;
        tb = foot - half * across;
    };
    double p11Dist, p22Dist;
    Vector3d r1a, r1b, r2a, r2b;
    tangents(p1, p11, p11Dist, r1a, r1b);
    tangents(p2, p22, p22Dist, r2a, r2b);

    bool farSideWrap = false, longWrap = false;
    if (constrained) {
        if (signOf(p1[axis]) == sign || signOf(p2[axis]) == sign) {
            if (crosses) outcome = WrapOutcome::MandatoryWrap;
            else if (signOf(p1[axis]) != signOf(p2[axis]) && signOf(near12[axis]) != sign) outcome = WrapOutcome::Wrapped;
            else return WrapOutcome::NoWrap;
        }
        const Vector3d r1am = r1a - p11, r1bm = r1b - p11, r2am = r2a - p22, r2bm = r2b - p22;
        const double alpha = std::acos(std::clamp(r1am.dot(r2bm) / (r1am.norm() * r2bm.norm()), -1.0, 1.0));
        const double beta = std::acos(std::clamp(r1bm.dot(r2am) / (r1bm.norm() * r2am.norm()), -1.0, 1.0));
        // Which candidates lie on the active side picks the pair, and how far round it goes.
        auto pick = [&](const Vector3d& a1, const Vector3d& a2, bool farWhenAlphaGreater) {
            out.r1 = a1;
            out.r2 = a2;
            farSideWrap = (alpha > beta) == farWhenAlphaGreater;
        };
        const bool r1aOn = signOf(r1a[axis]) == sign, r1bOn = signOf(r1b[axis]) == sign;
        if (r1aOn == r1bOn) {
            if (signOf(r2a[axis]) == sign) pick(r1b, r2a, false);
            else if (r1aOn || signOf(r2b[axis]) == sign) pick(r1a, r2b, true);
            else if (alpha > beta) { out.r1 = r1a; out.r2 = r2b; farSideWrap = true; }
            else { out.r1 = r1b; out.r2 = r2a; farSideWrap = true; }
        } else if (r1aOn) {
            pick(r1a, r2b, true);
        } else {
            pick(r1b, r2a, false);
        }
        const Vector3d sumMuscle = (out.r1 - p1) + (out.r2 - p2), sumRadial = (out.r1 - p11) + (out.r2 - p22);
        longWrap = sumRadial.dot(sumMuscle) < 0;
    } else {
        const Vector3d r1am = unitOrZero(r1a - p11), r1bm = unitOrZero(r1b - p11), r2am = unitOrZero(r2a - p22), r2bm = unitOrZero(r2b - p22);
        const double d1 = r1am.dot(r2am), d2 = r1am.dot(r2bm), d3 = r1bm.dot(r2am), d4 = r1bm.dot(r2bm);
        if (d1 > d2 && d1 > d3 && d1 > d4) { out.r1 = r1a; out.r2 = r2a; }
        else if (d2 > d3 && d2 > d4)       { out.r1 = r1a; out.r2 = r2b; }
        else if (d3 > d4)                  { out.r1 = r1b; out.r2 = r2a; }
        else                               { out.r1 = r1b; out.r2 = r2b; }
    }

    // The apex: where the plane through p1, p2 and the axis point between
    // them touches the cylinder, on the side the wrap goes.
    const double t = p11Dist / (p11Dist + p22Dist);
    const Vector3d mpt = p1 + t * (p2 - p1);
    const Vector3d axisPt = closestPointOnLine(mpt, kAxisPoint, kAxis);
    const Vector3d planeNormal0 = unitOrZero(unitOrZero(p1 - axisPt).cross(unitOrZero(p2 - axisPt)));
    const Vector3d apex1 = axisPt + radius * unitOrZero(kAxis.cross(planeNormal0));
    const Vector3d apex2 = axisPt + radius * unitOrZero(planeNormal0.cross(kAxis));
    const bool apex1Nearer = (mpt - apex1).squaredNorm() < (mpt - apex2).squaredNorm();
    const Vector3d apex = (apex1Nearer != farSideWrap) ? apex1 : apex2;

    // Slide r1 and r2 along their lines of tangency into the plane of p1, p2 and the apex.
    const Vector3d planeNormal = unitOrZero(unitOrZero(p1 - apex).cross(unitOrZero(p2 - apex)));
    const double d = -p1.dot(planeNormal);
    Vector3d r1p, r2p;
    const bool r1Inter = intersectSegmentPlane(out.r1 - 10 * kAxis, out.r1 + 10 * kAxis, planeNormal, d, r1p);
    const bool r2Inter = intersectSegmentPlane(out.r2 - 10 * kAxis, out.r2 + 10 * kAxis, planeNormal, d, r2p);
    // OpenSim measures along the line through p11 in the direction of p22 (the point, as a vector).
    if (r1Inter && (closestPointOnLine(r1p, p11, p22) - p22).squaredNorm() < (p11 - p22).squaredNorm()) out.r1 = r1p;
    if (r2Inter && (closestPointOnLine(r2p, p11, p22) - p11).squaredNorm() < (p22 - p11).squaredNorm()) out.r2 = r2p;

    // Both tangent points beyond the cylinder's ends: no wrap.
    const double halfLength = 0.5 * w.length;
    if ((out.r1.z() < -halfLength || out.r1.z() > halfLength) && (out.r2.z() < -halfLength || out.r2.z() > halfLength)) return WrapOutcome::NoWrap;

    makeSpiralPath(w, p1, p2, longWrap, onlyWrapOfPath, out);
    return outcome;
}

// ----------------------------------------------------------------- torus ---
// OpenSim's WrapTorus: a path through the torus' hole wraps over a cylinder
// of the tube's radius laid along the centre circle at the circle's point
// nearest the segment, constrained to the side facing the hole.

// The point of the centre circle (radius, about z, in z = 0) nearest the
// segment, as OpenSim finds it: from each end, the root along the line of
// its residual (which is the derivative of the squared distance to a circle
// of twice the radius: OpenSim's, kept), scaled onto the circle; the nearer,
// or the one on the quadrant's side. False when neither is on that side.
bool closestPointOnCentreCircle(double radius, const Vector3d& p1, const Vector3d& p2, int wrapSign, int wrapAxis, Vector3d& c) {
    auto fromEnd = [&](const Vector3d& from, const Vector3d& to) {
        const Vector3d n = unitOrZero(to - from);
        const double c2 = 2 * from.dot(n), c3 = from.x() * n.x() + from.y() * n.y(), c4 = n.x() * n.x() + n.y() * n.y(),
                     c5 = from.x() * from.x() + from.y() * from.y();
        double u = 0;
        for (int i = 0; i < 100; ++i) {
            const double s = std::sqrt(u * u * c4 + 2 * c3 * u + c5);
            if (!(s > 0)) break;
            const double residual = c2 + 2 * u - 2 * radius * (2 * c4 * u + 2 * c3) / s;
            const double slope = 2 - 4 * radius * (c4 / s - (c4 * u + c3) * (c4 * u + c3) / (s * s * s));
            if (!(std::abs(slope) > 0)) break;
            const double step = residual / slope;
            u -= step;
            if (std::abs(step) < 1e-12 * (1 + std::abs(u))) break;
        }
        return Vector3d(from + u * n);
    };
    const Vector3d a1 = fromEnd(p1, p2), a2 = fromEnd(p2, p1);
    auto distance = [&](const Vector3d& x) { return std::sqrt(std::max(0.0, x.squaredNorm() + radius * radius - 2 * radius * x.head<2>().norm())); };
    bool first = distance(a1) < distance(a2);
    if (wrapSign != 0) {
        const bool on1 = signOf(a1[wrapAxis]) == wrapSign, on2 = signOf(a2[wrapAxis]) == wrapSign;
        if (!on1 && !on2) return false;
        if (on1 != on2) first = on1;
    }
    const Vector3d& a = first ? a1 : a2;
    const double planar = a.head<2>().norm();
    c = Vector3d(a.x() * radius / planar, a.y() * radius / planar, 0);
    return planar > 0;
}

WrapOutcome wrapTorus(const WrapObject& w, bool onlyWrapOfPath, const Vector3d& p1, const Vector3d& p2, SegmentWrap& out) {
    Vector3d c;
    if (!closestPointOnCentreCircle(w.outerRadius, p1, p2, w.wrapSign, w.wrapAxis, c)) return WrapOutcome::NoWrap;
    // The cylinder's frame: x towards the torus' centre, y along -z, its axis z along the circle.
    WrapObject tube;
    tube.shape = WrapObject::Shape::Cylinder;
    tube.radius = w.radius;
    tube.length = 10000;
    tube.wrapAxis = 0;
    tube.wrapSign = 1;
    Eigen::Matrix3d R;
    R.row(0) = unitOrZero(-c);
    R.row(1) = Vector3d(0, 0, -1);
    R.row(2) = Vector3d(R.row(0)).cross(Vector3d(R.row(1)));
    SegmentWrap inTube;
    const WrapOutcome outcome = wrapCylinder(tube, onlyWrapOfPath, R * (p1 - c), R * (p2 - c), inTube);
    // OpenSim reports "wrapped" even when its cylinder did not wrap, with the
    // previous tangent points; a miss is a miss here.
    if (outcome == WrapOutcome::NoWrap || outcome == WrapOutcome::InsideRadius) return outcome;
    out.r1 = R.transpose() * inTube.r1 + c;
    out.r2 = R.transpose() * inTube.r2 + c;
    out.surfaceLength = inTube.surfaceLength;
    return WrapOutcome::Wrapped;
}

// ------------------------------------------------------------- ellipsoid ---
// In coordinates scaled by `factor` (3 / the sum of the radii), as OpenSim's
// algorithm works best with numbers near 1; the centre is the origin.

struct Ellipsoid {
    Vector3d a;       // the scaled radii
    Vector3d radii;   // the unscaled ones, which pick the special-case axis
};

// Graphics Gems IV's closest point on the ellipse (x/a)^2 + (y/b)^2 = 1 to (u, v).
void closestPointOnEllipse(double a, double b, double u, double v, double& x, double& y) {
    const double a2 = a * a, b2 = b * b, a2u2 = a2 * u * u, b2v2 = b2 * v * v;
    const bool nearX = std::abs(u) <= kRoundoff, nearY = std::abs(v) <= kRoundoff;
    if (nearX && nearY) {
        if (a < b) { x = u < 0 ? -a : a; y = v; }
        else { x = u; y = v < 0 ? -b : b; }
        return;
    }
    if (nearX) {
        if (a >= b || std::abs(v) >= b - a2 / b) { x = u; y = v >= 0 ? b : -b; }
        else { y = b2 * v / (b2 - a2); const double ydb = y / b; x = a * std::sqrt(std::abs(1 - ydb * ydb)); }
        return;
    }
    if (nearY) {
        if (b >= a || std::abs(u) >= a - b2 / a) { x = u >= 0 ? a : -a; y = v; }
        else { x = a2 * u / (a2 - b2); const double xda = x / a; y = b * std::sqrt(std::abs(1 - xda * xda)); }
        return;
    }
    double t = (u / a) * (u / a) + (v / b) * (v / b) < 1 ? 0.0 : std::max(a, b) * std::sqrt(u * u + v * v);
    double P = 0, Q = 0;
    for (int i = 0; i < 64; ++i) {
        P = t + a2;
        Q = t + b2;
        const double f = P * P * Q * Q - a2u2 * Q * Q - b2v2 * P * P;
        if (std::abs(f) < 1e-9) break;
        t -= f / (2 * (P * Q * (P + Q) - a2u2 * Q - b2v2 * P));
    }
    x = a2 * u / P;
    y = b2 * v / Q;
}

// Graphics Gems IV's closest point on the ellipsoid to p, reduced to an
// ellipse near a coordinate plane (specialAxis, or the narrowest plane p is
// on). False, leaving `c` as it was, when Newton's iteration does not converge.
bool closestPointOnEllipsoid(const Ellipsoid& e, const Vector3d& p, Vector3d& c, int specialAxis = -1) {
    if (specialAxis < 0) {
        double narrowest = std::numeric_limits<double>::infinity();
        for (int i = 0; i < 3; ++i)
            if (std::abs(p[i]) <= kRoundoff) {
                const double sum = e.radii.sum() - e.radii[i];
                if (narrowest > sum) { specialAxis = i; narrowest = sum; }
            }
    }
    const Vector3d& a = e.a;
    if (specialAxis == 0) { c.x() = p.x(); closestPointOnEllipse(a[1], a[2], p.y(), p.z(), c.y(), c.z()); return true; }
    if (specialAxis == 1) { c.y() = p.y(); closestPointOnEllipse(a[2], a[0], p.z(), p.x(), c.z(), c.x()); return true; }
    if (specialAxis == 2) { c.z() = p.z(); closestPointOnEllipse(a[0], a[1], p.x(), p.y(), c.x(), c.y()); return true; }
    const Vector3d a2 = a.cwiseProduct(a), a2u2 = a2.cwiseProduct(p.cwiseProduct(p));
    double t = p.cwiseQuotient(a).squaredNorm() < 1 ? 0.0 : a.maxCoeff() * p.norm();
    for (int i = 0; i < 64; ++i) {
        const double P = t + a2[0], Q = t + a2[1], R = t + a2[2];
        const double f = P * P * Q * Q * R * R - a2u2[0] * Q * Q * R * R - a2u2[1] * P * P * R * R - a2u2[2] * P * P * Q * Q;
        if (std::abs(f) < 1e-9) {
            c = Vector3d(a2[0] * p[0] / P, a2[1] * p[1] / Q, a2[2] * p[2] / R);
            return true;
        }
        const double PQ = P * Q, PR = P * R, QR = Q * R, PQR = P * Q * R;
        t -= f / (2 * (PQR * (QR + PR + PQ) - a2u2[0] * QR * (Q + R) - a2u2[1] * PR * (P + R) - a2u2[2] * PQ * (P + Q)));
    }
    return false;
}

// OpenSim's calcTangentPoint: moves r1 (from c1) within the wrapping plane
// vs.x + vs4 = 0 until p1 -> r1 is tangent to the ellipsoid, by damped
// Gauss-Newton on four residuals (plane, surface, and the tangent plane
// through r1 containing p1).
void calcTangentPoint(double p1e, Vector3d& r1, const Vector3d& p1, const Vector3d& a, const Vector3d& vs, double vs4) {
    if (std::abs(p1e) < 1e-4) {
        r1 = p1;
        return;
    }
    const Vector3d a2 = a.cwiseProduct(a);
    Vector3d nr1 = 2 * r1.cwiseQuotient(a2);
    double d1 = -nr1.dot(r1);
    Eigen::Vector4d ee;
    auto residuals = [&] {
        nr1 = 2 * r1.cwiseQuotient(a2);
        ee[0] = vs.dot(r1) + vs4;
        ee[1] = r1.cwiseQuotient(a).squaredNorm() - 1;
        ee[2] = nr1.dot(r1) + d1;
        ee[3] = nr1.dot(p1) + d1;
        return ee.squaredNorm();
    };
    double ssq = residuals(), ssqo = ssq, alpha = 0.01;
    const Vector3d p1m = unitOrZero(p1);
    constexpr double kTiny = 1e-8;
    constexpr int kMaxIterations = 50, kMaxInner = 1000;
    for (int nit = 0; ssq > kTiny && nit < kMaxIterations; ++nit) {
        Eigen::Matrix4d dedth;
        for (int i = 0; i < 3; ++i) {
            dedth(i, 0) = vs[i];
            dedth(i, 1) = 2 * r1[i] / a2[i];
            dedth(i, 2) = 2 * (2 * r1[i]) / a2[i];
            dedth(i, 3) = 2 * p1[i] / a2[i];
        }
        dedth.row(3) << 0, 0, 1, 1;
        const double pcos = unitOrZero(p1 - r1).dot(p1m);
        const double dd = pcos > 0.1 ? 1 - std::pow(pcos, 100) : 1.0;
        const Eigen::Vector4d v = -dedth * ee;
        Eigen::Matrix4d normal = dedth * dedth.transpose();
        const Eigen::Vector4d diag = normal.diagonal();
        Eigen::Vector4d vt = Eigen::Vector4d::Zero();
        for (int nit2 = 0; ssq >= ssqo && nit2 < kMaxInner; ++nit2) {
            normal.diagonal() = diag * (1 + alpha);
            vt = dd * (normal.inverse() * v) / 16;
            r1 += vt.head<3>();
            d1 += vt[3];
            ssqo = ssq;
            ssq = residuals();
            alpha *= 4;
        }
        alpha /= 8;
        double fakt = 0.5;
        for (int nit2 = 0; ssq <= ssqo && nit2 < kMaxInner; ++nit2) {
            fakt *= 2;
            r1 += vt.head<3>() * fakt;
            d1 += vt[3] * fakt;
            ssqo = ssq;
            ssq = residuals();
        }
        r1 -= vt.head<3>() * fakt;
        d1 -= vt[3] * fakt;
        ssq = residuals();
        ssqo = ssq;
    }
}

// OpenSim's CalcDistanceOnEllipsoid: the path from r1 to r2 in the wrapping
// plane, sampled about every millimetre by rays from a point of the plane on
// the most normal axis; its polyline length, and the samples next to r1 and r2.
double calcDistanceOnEllipsoid(const Vector3d& r1, const Vector3d& r2, const Vector3d& a, double factor, const Vector3d& vs, double vs4,
                               bool farSide, Vector3d& afterR1, Vector3d& beforeR2, int& numPoints) {
    constexpr double kSegmentLength = 0.001;
    const double len = (r1 - r2).norm() / factor;
    if (len < kSegmentLength) {
        afterR1 = r2;
        beforeR2 = r1;
        numPoints = 2;
        return len * factor;
    }
    const int segments = std::min(499, static_cast<int>(len / kSegmentLength));
    int imax = 0;
    for (int i = 1; i < 3; ++i)
        if (std::abs(vs[i]) > std::abs(vs[imax])) imax = i;
    Vector3d u = Vector3d::Zero();
    u[imax] = 1;
    const Vector3d a0 = ((-vs4) / vs.dot(u)) * u;
    const Vector3d ar1 = unitOrZero(r1 - a0), ar2 = unitOrZero(r2 - a0);
    const double phi0 = std::acos(std::clamp(ar1.dot(ar2), -1.0, 1.0));
    const double dphi = farSide ? -(2 * kPi - phi0) / segments : phi0 / segments;
    const Vector3d vsz = unitOrZero(ar1.cross(ar2)), vsy = vsz.cross(ar1);
    const Vector3d f2 = a0.cwiseQuotient(a);
    const double cc = f2.squaredNorm() - 1;
    double length = 0;
    Vector3d previous = r1;
    numPoints = segments + 1;
    for (int i = 0; i < segments - 1; ++i) {
        const double phi = (i + 1) * dphi;
        const Vector3d ray = std::cos(phi) * ar1 + std::sin(phi) * vsy;
        const Vector3d f1 = ray.cwiseQuotient(a);
        const double aa = f1.squaredNorm(), bb = 2 * f1.dot(f2);
        const double mu3 = (-bb + std::sqrt(bb * bb - 4 * aa * cc)) / (2 * aa);
        const Vector3d s = a0 + mu3 * ray;
        if (i == 0) afterR1 = s;
        beforeR2 = s;
        length += (s - previous).norm();
        previous = s;
    }
    if (segments == 1) { afterR1 = r2; beforeR2 = r1; }
    return length + (r2 - previous).norm();
}

WrapOutcome wrapEllipsoid(const WrapObject& w, PathWrap::Method method, const Vector3d& point1, const Vector3d& point2, SegmentWrap& out) {
    constexpr double kMuBlendMin = 0.7073, kMuBlendMax = 0.9, kSvBoundaryBlend = 0.3;
    constexpr int kFanSamples = 300;
    const double factor = 3 / w.radii.sum();
    const Ellipsoid e{w.radii * factor, w.radii};
    const Vector3d& a = e.a;
    const Vector3d p1 = point1 * factor, p2 = point2 * factor;
    const double p1e = p1.cwiseQuotient(a).squaredNorm() - 1, p2e = p2.cwiseQuotient(a).squaredNorm() - 1;
    if (p1e < -1e-4 || p2e < -1e-4) return WrapOutcome::InsideRadius;
    const Vector3d p1p2 = p1 - p2;
    if (std::abs(unitOrZero(p1).dot(unitOrZero(p2)) - 1) < 1e-4) return WrapOutcome::NoWrap;  // the ends are in line with the centre
    // The segment must cross the ellipsoid: p2 + l (p1 - p2) on it for two l within (0, 1).
    const Vector3d f1 = p1p2.cwiseQuotient(a), f2 = p2.cwiseQuotient(a);
    const double aa = f1.squaredNorm(), bb = 2 * f1.dot(f2), cc = f2.squaredNorm() - 1, disc = bb * bb - 4 * aa * cc;
    if (disc < 0) return WrapOutcome::NoWrap;
    const double l1 = (-bb + std::sqrt(disc)) / (2 * aa), l2 = (-bb - std::sqrt(disc)) / (2 * aa);
    if (!(0 < l1 && l1 < 1) || !(0 < l2 && l2 < 1)) return WrapOutcome::NoWrap;
    const Vector3d x1 = p2 + l1 * p1p2, x2 = p2 + l2 * p1p2, x1x2 = x2 - x1;

    // The wrapping plane holds p1, p2 and c1, a surface point found from the
    // chord x1x2: Frans' technique (where the chord crosses the plane of its
    // most parallel axis) and the fan (the mean direction from chord points
    // to their closest surface points), blended by how parallel that axis is.
    Vector3d mu = unitOrZero(p1p2).cwiseAbs(), t, c1 = Vector3d::Zero(), sv = Vector3d::Zero();
    Vector3d tSv[3], tC1[3];
    for (int i = 0; i < 3; ++i) {
        t[i] = -x1[i] / x1x2[i];
        tSv[i] = x1 + t[i] * x1x2;
        tC1[i] = tSv[i];
        closestPointOnEllipsoid(e, tSv[i], tC1[i], i);
    }
    int bestMu = 0;
    for (int i = 1; i < 3; ++i)
        if (mu[i] > mu[bestMu]) bestMu = i;
    double fanWeight = -std::numeric_limits<double>::infinity();
    if (method == PathWrap::Method::Hybrid || method == PathWrap::Method::Axial) {
        if (method == PathWrap::Method::Hybrid && mu[bestMu] > kMuBlendMin) {
            // Fade Frans' result out as its crossing nears the chord's ends.
            double s = 1;
            if (t[bestMu] < 0 || t[bestMu] > 1) s = 0;
            else if (t[bestMu] < kSvBoundaryBlend) s = t[bestMu] / kSvBoundaryBlend;
            else if (t[bestMu] > 1 - kSvBoundaryBlend) s = (1 - t[bestMu]) / kSvBoundaryBlend;
            if (s < 1) mu[bestMu] = kMuBlendMin + s * (mu[bestMu] - kMuBlendMin);
        }
        if (method == PathWrap::Method::Axial || mu[bestMu] > kMuBlendMin) {
            c1 = tC1[bestMu];
            sv = tSv[bestMu];
        }
        if (method == PathWrap::Method::Hybrid && mu[bestMu] < kMuBlendMax) {
            Vector3d sum = Vector3d::Zero();
            const Vector3d middle = x1 + 0.5 * x1x2;
            Vector3d blade = tC1[0];
            for (int i = 1; i < kFanSamples - 1; ++i) {
                const Vector3d onChord = x1 + (static_cast<double>(i) / kFanSamples) * x1x2;
                closestPointOnEllipsoid(e, onChord, blade);
                sum += unitOrZero(blade - onChord);
            }
            const Vector3d fanPoint = middle + unitOrZero(sum);
            if (mu[bestMu] <= kMuBlendMin) {
                c1 = fanPoint;
                closestPointOnEllipsoid(e, fanPoint, c1);
                sv = middle;
                fanWeight = 1;
            } else {
                const double tt = (mu[bestMu] - kMuBlendMin) / (kMuBlendMax - kMuBlendMin);
                Vector3d fanC1 = fanPoint;
                closestPointOnEllipsoid(e, fanPoint, fanC1);
                const Vector3d blended = tt * c1 + (1 - tt) * fanC1;
                sv = tt * sv + (1 - tt) * middle;
                c1 = blended;
                closestPointOnEllipsoid(e, blended, c1);
                fanWeight = 1 - tt;
            }
        }
    } else {
        sv = x1 + 0.5 * x1x2;
        c1 = sv;
        closestPointOnEllipsoid(e, sv, c1);
    }
    // Start the tangent points at c1 so they stay on its side.
    bool fromC1 = true;
    if (method == PathWrap::Method::Axial) fromC1 = t[bestMu] > 0 && t[bestMu] < 1;
    Vector3d r1 = fromC1 ? c1 : x1, r2 = fromC1 ? c1 : x2;

    // A quadrant: flip c1 to the active side, pulled towards the middle by the fan's weight.
    if (w.wrapSign != 0 && signOf(c1[w.wrapAxis]) != w.wrapSign) {
        const int axis = w.wrapAxis;
        const double original = c1[axis];
        c1[axis] = -c1[axis];
        r1 = r2 = c1;
        // OpenSim meant to give a pure Frans solution a fan weight here too, but
        // its test (EQUAL_WITHIN_ERROR against -infinity) is never true, so a
        // pure Frans c1 is flipped without the pull; so is ours.
        if (fanWeight > 0) {
            const double bisection = (original + c1[axis]) / 2;
            c1[axis] += fanWeight * (bisection - c1[axis]);
            const Vector3d pulled = c1;
            closestPointOnEllipsoid(e, pulled, c1);
        }
    }

    const Vector3d vs = unitOrZero(p1p2.cross(p1 - c1));
    const double vs4 = -vs.dot(c1);
    calcTangentPoint(p1e, r1, p1, a, vs, vs4);
    calcTangentPoint(p2e, r2, p2, a, vs, vs4);

    Vector3d afterR1, beforeR2;
    int numPoints = 0;
    double length = calcDistanceOnEllipsoid(r1, r2, a, factor, vs, vs4, false, afterR1, beforeR2, numPoints);
    // A quadrant wrap that leaves r1 or r2 going back towards its end went the wrong way: take the far side.
    if (w.wrapSign != 0 && numPoints > 2 &&
        (unitOrZero(p1 - r1).dot(unitOrZero(afterR1 - r1)) > 0 || unitOrZero(p2 - r2).dot(unitOrZero(beforeR2 - r2)) > 0))
        length = calcDistanceOnEllipsoid(r1, r2, a, factor, vs, vs4, true, afterR1, beforeR2, numPoints);
    out.surfaceLength = length / factor;
    out.r1 = r1 / factor;
    out.r2 = r2 / factor;
    return WrapOutcome::MandatoryWrap;
}

}  // namespace

WrapOutcome calcSegmentWrap(const WrapObject& object, PathWrap::Method method, bool onlyWrapOfPath, const Eigen::Vector3d& p1,
                            const Eigen::Vector3d& p2, SegmentWrap& result) {
    switch (object.shape) {
        case WrapObject::Shape::Sphere: return wrapSphere(object, p1, p2, result);
        case WrapObject::Shape::Cylinder: return wrapCylinder(object, onlyWrapOfPath, p1, p2, result);
        case WrapObject::Shape::Ellipsoid: return wrapEllipsoid(object, method, p1, p2, result);
        case WrapObject::Shape::Torus: return wrapTorus(object, onlyWrapOfPath, p1, p2, result);
    }
    return WrapOutcome::NoWrap;
}

}  // namespace rtmsk
