#pragma once
// OpenSim's SmoothSegmentedFunction: a C2 curve y(x) made of up to five
// quintic Bezier "corners", each from (x0, y0) with slope dydx0 to (x1, y1)
// with slope dydx1, its control points pulled towards the tangents'
// intersection by the curviness; beyond its ends the curve continues along
// its end slopes. Millard2012EquilibriumMuscle's active force-length and
// force-velocity curves are built this way, from their XML parameters, by
// the same construction as OpenSim's SmoothSegmentedFunctionFactory (written
// here from its documented formulas). Evaluating y at x solves x(u) = x on
// the segment by safeguarded Newton to rounding, then evaluates y(u).

namespace rtmsk {

struct BezierCurve {
    static constexpr int kMaxSegments = 5;
    int segments = 0;
    double x[kMaxSegments][6] = {}, y[kMaxSegments][6] = {};
    double xBegin = 0, xEnd = 0, yBegin = 0, yEnd = 0, slopeBegin = 0, slopeEnd = 0;

    // [rt] Allocates nothing.
    double calcValue(double at) const;
};

// The corner from (x0, y0, dydx0) to (x1, y1, dydx1) with the scaled
// curviness c in [0, 1]; throws std::invalid_argument when the tangents do
// not make a C-shaped corner (OpenSim refuses those too).
void appendBezierCorner(BezierCurve& curve, double x0, double y0, double dydx0, double x1, double y1, double dydx1, double c);

// ActiveForceLengthCurve: min_norm_active_fiber_length, transition_norm_fiber_length,
// max_norm_active_fiber_length, shallow_ascending_slope, minimum_value (curviness 1).
BezierCurve makeActiveForceLengthCurve(double minActiveLength, double transitionLength, double maxActiveLength,
                                       double shallowAscendingSlope, double minimumValue);

// ForceVelocityCurve, normalised velocity in [-1, 1] (lengthening positive).
BezierCurve makeForceVelocityCurve(double concentricSlopeAtVmax, double concentricSlopeNearVmax, double isometricSlope,
                                   double eccentricSlopeAtVmax, double eccentricSlopeNearVmax, double maxEccentricMultiplier,
                                   double concentricCurviness, double eccentricCurviness);

}  // namespace rtmsk
