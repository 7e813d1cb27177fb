#include "multibody/passive_force.hpp"

#include <algorithm>

namespace rtmsk {

namespace {

// Simbody's Function::Step: y0 to y1 as x goes from x0 to x1 along
// 10t^3 - 15t^4 + 6t^5, constant outside.
double calcSmoothStep(double y0, double y1, double x0, double x1, double x) {
    const double t = std::clamp((x - x0) / (x1 - x0), 0.0, 1.0);
    return y0 + (y1 - y0) * t * t * t * (10 - 15 * t + 6 * t * t);
}

}  // namespace

double calcCoordinateLimitForce(const CoordinateLimitForce& f, double q, double qdot) {
    const double kUp = calcSmoothStep(0, f.upperStiffness, f.upperLimit, f.upperLimit + f.transition, q);
    const double kLow = calcSmoothStep(f.lowerStiffness, 0, f.lowerLimit - f.transition, f.lowerLimit, q);
    const double damping = -f.damping * (kUp / f.upperStiffness + kLow / f.lowerStiffness) * qdot;
    return -kUp * (q - f.upperLimit) + kLow * (f.lowerLimit - q) + damping;
}

double calcCoordinateLimitPotentialEnergy(const CoordinateLimitForce& f, double q) {
    double k, delta;
    if (q > f.upperLimit) k = f.upperStiffness, delta = q - f.upperLimit;
    else if (q < f.lowerLimit) k = f.lowerStiffness, delta = f.lowerLimit - q;
    else return 0;
    const double w = f.transition;
    if (delta >= w) return k * ((-2.0 / 14.0) * w * w + 0.5 * delta * delta);
    // The integral of k(x) x dx with k(x) the smooth step's stiffness.
    const double x = delta / w;
    return k * x * x * x * (2.0 - 2.5 * x + (6.0 / 7.0) * x * x) * delta * delta;
}

}  // namespace rtmsk
