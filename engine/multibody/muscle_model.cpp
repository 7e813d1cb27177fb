#include "multibody/muscle_model.hpp"

#include <algorithm>
#include <cmath>

namespace rtmsk {

double calcThelenActiveForceLength(const Muscle& m, double normFiberLength) {
    const double d = normFiberLength - 1.0;
    return std::exp(-d * d / m.kShapeActive);
}

namespace {

// Thelen 2003, eqs. 6-7: velocity (normalised) as a function of the active
// force Fm = a * fal * fv, and its slope; linear outside (0, threshold * Fmax_eccentric).
struct VelocityOfForce {
    double velocity, slope;
};

VelocityOfForce calcVelocityOfForce(const Muscle& m, double a, double fal, double force) {
    const double afl = a * fal;
    const double asymptoteEccentric = afl * m.flen;
    const double threshold = m.fvExtrapolationThreshold * asymptoteEccentric;
    const double scale = 0.25 + 0.75 * a;
    auto curve = [&](double fm) {
        double b, db;
        if (fm <= afl) {
            b = afl + fm / m.af;
            db = 1 / m.af;
        } else {
            b = (2 + 2 / m.af) * (afl * m.flen - fm) / (m.flen - 1);
            db = -(2 + 2 / m.af) / (m.flen - 1);
        }
        const double v = scale * (fm - afl) / b;
        const double dv = scale / b - scale * (fm - afl) / (b * b) * db;
        return VelocityOfForce{v, dv};
    };
    if (force > 0 && force < threshold) return curve(force);
    const double f0 = force <= 0 ? 0.0 : threshold;
    const VelocityOfForce at = curve(f0);
    return {at.velocity + at.slope * (force - f0), at.slope};
}

}  // namespace

double calcThelenFiberVelocity(const Muscle& m, double a, double fal, double force) { return calcVelocityOfForce(m, a, fal, force).velocity; }

double calcThelenForceVelocity(const Muscle& m, double a, double fal, double normFiberVelocity) {
    // OpenSim's Newton iteration (calcfvInv): from the isometric force, to a
    // velocity error below 1e-6, at most 100 steps. No active force (fal
    // underflowed far from optimal length): the multiplier does not matter.
    if (!(a * fal > 0)) return 1.0;
    double force = a * fal;
    for (int iteration = 0; iteration < 100; ++iteration) {
        const VelocityOfForce v = calcVelocityOfForce(m, a, fal, force);
        const double error = v.velocity - normFiberVelocity;
        if (std::abs(error) < 1e-6) break;
        if (std::abs(v.slope) > 1e-300) force -= error / v.slope;
    }
    return std::max(0.0, force / (a * fal));
}

RigidTendonFiber calcRigidTendonFiber(const Muscle& m, double pathLength, double pathSpeed, double activation) {
    RigidTendonFiber r;
    const double height = m.optimalFiberLength * std::sin(m.pennationAngleAtOptimal);
    const double maxSin = std::sin(m.maximumPennationAngle);
    const double alongTendon = pathLength - m.tendonSlackLength;
    r.fiberLength = std::sqrt(height * height + alongTendon * alongTendon);
    // Fixed-width pennation, OpenSim's calcPennationAngle (of a length in m).
    const auto calcPennation = [&](double length) {
        if (!(height > 2.220446049250313e-16)) return 0.0;
        if (!(length > height / maxSin)) return m.maximumPennationAngle;
        const double sinPennation = height / length;
        return sinPennation < maxSin ? std::asin(sinPennation) : m.maximumPennationAngle;
    };
    if (m.curves == Muscle::Curves::Millard2012) {
        // Millard2012EquilibriumMuscle::calcInextensibleTendonActiveFiberForce
        // (the path OpenSim 4's StaticOptimization takes): no force at or
        // below the minimum fibre length; else F0 a fal fv cos(phi), where
        // OpenSim evaluates phi at the *normalised* fibre length
        // (calcPennationAngle(lceN) in calcActiveFiberForceAlongTendon), so
        // the factor is nearly 1 for every muscle. That is reproduced here,
        // since OpenSim's output is the reference; r.pennation is the true angle.
        r.pennation = calcPennation(r.fiberLength);
        r.fiberVelocity = pathSpeed * std::cos(r.pennation);
        if (r.fiberLength <= m.minimumFiberLength) return r;
        const double normLength = r.fiberLength / m.optimalFiberLength;
        const double fal = m.activeForceLength.calcValue(normLength);
        const double fv = m.forceVelocity.calcValue(r.fiberVelocity / (m.optimalFiberLength * m.maxContractionVelocity));
        r.activeForce = m.maxIsometricForce * activation * fal * fv * std::cos(calcPennation(normLength));
        return r;
    }
    const double minimumFiberLength = std::max(1e-12, height / maxSin);
    if (!(r.fiberLength > minimumFiberLength)) {
        r.pennation = m.maximumPennationAngle;
        return r;
    }
    const double sinPennation = height / r.fiberLength;
    r.pennation = sinPennation < maxSin ? std::asin(sinPennation) : m.maximumPennationAngle;
    const double cosPennation = std::cos(r.pennation);
    r.fiberVelocity = pathSpeed * cosPennation;
    const double a = std::clamp(activation, 0.01, 1.0);
    const double fal = calcThelenActiveForceLength(m, r.fiberLength / m.optimalFiberLength);
    const double fv = calcThelenForceVelocity(m, a, fal, r.fiberVelocity / (m.optimalFiberLength * m.maxContractionVelocity));
    r.activeForce = m.maxIsometricForce * a * fal * fv * cosPennation;
    return r;
}

}  // namespace rtmsk
