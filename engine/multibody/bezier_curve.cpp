#include "multibody/bezier_curve.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace rtmsk {

namespace {

// Bernstein form of a quintic and its first derivative in u.
double evalQuintic(const double p[6], double u) {
    const double v = 1 - u;
    const double u2 = u * u, v2 = v * v;
    return p[0] * v2 * v2 * v + 5 * p[1] * u * v2 * v2 + 10 * p[2] * u2 * v2 * v + 10 * p[3] * u2 * u * v2 + 5 * p[4] * u2 * u2 * v +
           p[5] * u2 * u2 * u;
}

double evalQuinticSlope(const double p[6], double u) {
    const double v = 1 - u;
    const double u2 = u * u, v2 = v * v;
    return 5 * ((p[1] - p[0]) * v2 * v2 + 4 * (p[2] - p[1]) * u * v2 * v + 6 * (p[3] - p[2]) * u2 * v2 + 4 * (p[4] - p[3]) * u2 * u * v +
                (p[5] - p[4]) * u2 * u2);
}

double scaleCurviness(double curviness) { return 0.1 + 0.8 * curviness; }

}  // namespace

double BezierCurve::calcValue(double at) const {
    if (at < xBegin) return yBegin + slopeBegin * (at - xBegin);
    if (at > xEnd) return yEnd + slopeEnd * (at - xEnd);
    int s = 0;
    while (s + 1 < segments && at >= x[s][5]) ++s;
    // x(u) is monotonic on a corner: Newton, kept inside a shrinking bracket.
    double lo = 0, hi = 1, u = (at - x[s][0]) / (x[s][5] - x[s][0]);
    for (int iteration = 0; iteration < 60; ++iteration) {
        const double error = evalQuintic(x[s], u) - at;
        if (error == 0) break;
        (error > 0 ? hi : lo) = u;
        const double slope = evalQuinticSlope(x[s], u);
        double next = slope != 0 ? u - error / slope : 0.5 * (lo + hi);
        if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
        if (std::abs(next - u) < 1e-16) {
            u = next;
            break;
        }
        u = next;
    }
    return evalQuintic(y[s], u);
}

void appendBezierCorner(BezierCurve& curve, double x0, double y0, double dydx0, double x1, double y1, double dydx1, double c) {
    if (curve.segments == BezierCurve::kMaxSegments) throw std::invalid_argument("Bezier curve: too many segments");
    // Where the two tangents meet; parallel tangents meet "half way".
    const double xC = std::abs(dydx0 - dydx1) > 1.4901161193847656e-08 ? (y1 - y0 - x1 * dydx1 + x0 * dydx0) / (dydx0 - dydx1) : 0.5 * (x0 + x1);
    const double yC = (xC - x1) * dydx1 + y1;
    const double a = (xC - x0) * (xC - x0) + (yC - y0) * (yC - y0);
    const double b = (xC - x1) * (xC - x1) + (yC - y1) * (yC - y1);
    const double chord = (x1 - x0) * (x1 - x0) + (y1 - y0) * (y1 - y0);
    if (!(chord > a && chord > b))
        throw std::invalid_argument("Bezier curve: the tangents at x = " + std::to_string(x0) + " and " + std::to_string(x1) +
                                    " do not make a C-shaped corner");
    const double x0Mid = x0 + c * (xC - x0), y0Mid = y0 + c * (yC - y0);
    const double x1Mid = x1 + c * (xC - x1), y1Mid = y1 + c * (yC - y1);
    const double xs[6] = {x0, x0Mid, x0Mid, x1Mid, x1Mid, x1}, ys[6] = {y0, y0Mid, y0Mid, y1Mid, y1Mid, y1};
    for (int k = 0; k < 6; ++k) {
        curve.x[curve.segments][k] = xs[k];
        curve.y[curve.segments][k] = ys[k];
    }
    ++curve.segments;
}

BezierCurve makeActiveForceLengthCurve(double x0, double x1, double x3, double dydx, double ylow) {
    constexpr double x2 = 1.0;  // optimal length
    if (!(x0 >= 0 && x1 > x0 + 1.49e-8 && x2 > x1 + 1.49e-8 && x3 > x2 + 1.49e-8))
        throw std::invalid_argument("active force-length curve: needs 0 <= min_norm_active_fiber_length < transition_norm_fiber_length < 1 < max_norm_active_fiber_length");
    if (!(ylow >= 0)) throw std::invalid_argument("active force-length curve: minimum_value must be at least 0");
    if (!(dydx >= 0 && dydx < (1 - ylow) / (x2 - x1)))
        throw std::invalid_argument("active force-length curve: shallow_ascending_slope must be in [0, " + std::to_string((1 - ylow) / (x2 - x1)) + ")");
    const double c = scaleCurviness(1.0);
    // Five corners: foot of the steep ascending limb, its knee into the
    // shallow plateau, the plateau's shoulder at optimal length, the
    // descending limb's shoulder and its foot.
    const double xDelta = 0.05 * x2;
    const double xs = x2 - xDelta;
    const double y0 = 0, dydx0 = 0;
    const double y1 = 1 - dydx * (xs - x1);
    const double dydx01 = 1.25 * (y1 - y0) / (x1 - x0);
    const double x01 = x0 + 0.5 * (x1 - x0), y01 = y0 + 0.5 * (y1 - y0);
    const double x1s = x1 + 0.5 * (xs - x1), y1s = y1 + 0.5 * (1 - y1), dydx1s = dydx;
    const double y2 = 1, dydx2 = 0, dydx3 = 0;
    const double x23 = (x2 + xDelta) + 0.5 * (x3 - (x2 + xDelta)), y23 = y2 + 0.5 * (0 - y2);
    const double dydx23 = (0 - y2) / ((x3 - xDelta) - (x2 + xDelta));
    BezierCurve curve;
    appendBezierCorner(curve, x0, ylow, dydx0, x01, y01, dydx01, c);
    appendBezierCorner(curve, x01, y01, dydx01, x1s, y1s, dydx1s, c);
    appendBezierCorner(curve, x1s, y1s, dydx1s, x2, y2, dydx2, c);
    appendBezierCorner(curve, x2, y2, dydx2, x23, y23, dydx23, c);
    appendBezierCorner(curve, x23, y23, dydx23, x3, ylow, dydx3, c);
    curve.xBegin = x0;
    curve.xEnd = x3;
    curve.yBegin = curve.yEnd = ylow;
    curve.slopeBegin = curve.slopeEnd = 0;
    return curve;
}

BezierCurve makeForceVelocityCurve(double dydxC, double dydxNearC, double dydxIso, double dydxE, double dydxNearE, double fmaxE,
                                   double concentricCurviness, double eccentricCurviness) {
    if (!(fmaxE > 1)) throw std::invalid_argument("force-velocity curve: max_eccentric_velocity_force_multiplier must exceed 1");
    if (!(dydxC >= 0 && dydxC < 1)) throw std::invalid_argument("force-velocity curve: concentric_slope_at_vmax must be in [0, 1)");
    if (!(dydxNearC > dydxC && dydxNearC <= 1))
        throw std::invalid_argument("force-velocity curve: concentric_slope_near_vmax must be in (concentric_slope_at_vmax, 1]");
    if (!(dydxIso > 1)) throw std::invalid_argument("force-velocity curve: isometric_slope must exceed 1");
    if (!(dydxE >= 0 && dydxE < fmaxE - 1))
        throw std::invalid_argument("force-velocity curve: eccentric_slope_at_vmax must be in [0, max_eccentric_velocity_force_multiplier - 1)");
    if (!(dydxNearE >= dydxE && dydxNearE < fmaxE - 1))
        throw std::invalid_argument("force-velocity curve: eccentric_slope_near_vmax must be in [eccentric_slope_at_vmax, max_eccentric_velocity_force_multiplier - 1)");
    if (!(concentricCurviness >= 0 && concentricCurviness <= 1 && eccentricCurviness >= 0 && eccentricCurviness <= 1))
        throw std::invalid_argument("force-velocity curve: curviness must be in [0, 1]");
    const double cC = scaleCurviness(concentricCurviness), cE = scaleCurviness(eccentricCurviness);
    const double xC = -1, yC = 0, xNearC = -0.9;
    const double yNearC = yC + 0.5 * dydxNearC * (xNearC - xC) + 0.5 * dydxC * (xNearC - xC);
    const double xIso = 0, yIso = 1, xE = 1, yE = fmaxE, xNearE = 0.9;
    const double yNearE = yE + 0.5 * dydxNearE * (xNearE - xE) + 0.5 * dydxE * (xNearE - xE);
    BezierCurve curve;
    appendBezierCorner(curve, xC, yC, dydxC, xNearC, yNearC, dydxNearC, cC);
    appendBezierCorner(curve, xNearC, yNearC, dydxNearC, xIso, yIso, dydxIso, cC);
    appendBezierCorner(curve, xIso, yIso, dydxIso, xNearE, yNearE, dydxNearE, cE);
    appendBezierCorner(curve, xNearE, yNearE, dydxNearE, xE, yE, dydxE, cE);
    curve.xBegin = xC;
    curve.xEnd = xE;
    curve.yBegin = yC;
    curve.yEnd = yE;
    curve.slopeBegin = dydxC;
    curve.slopeEnd = dydxE;
    return curve;
}

}  // namespace rtmsk
