#pragma once
// The muscle models static optimisation uses, as OpenSim computes them with
// an inextensible tendon (calcInextensibleTendonActiveFiberForce): the fibre
// is what the path leaves beyond the tendon slack length, at constant width
// (so its pennation grows as it shortens), and its active force along the
// tendon is
//   F0 * a * fal(l / l0) * fv(v / (l0 * vmax)) * cos(pennation)
// Thelen2003Muscle: his Gaussian active force-length curve and his
// force-velocity curve (activation-dependent), extrapolated linearly beyond
// the set threshold. Millard2012EquilibriumMuscle: its Bezier curves, no
// force at or below its minimum fibre length, and OpenSim's pennation factor
// (see calcRigidTendonFiber).
#include "multibody/model.hpp"

namespace rtmsk {

struct RigidTendonFiber {
    double fiberLength = 0;    // m
    double pennation = 0;      // rad
    double fiberVelocity = 0;  // m/s, lengthening positive
    double activeForce = 0;    // N along the tendon
};

// [rt] Allocates nothing.
RigidTendonFiber calcRigidTendonFiber(const Muscle& muscle, double pathLength, double pathSpeed, double activation);

// Thelen's curves, exposed for their tests.
double calcThelenActiveForceLength(const Muscle& muscle, double normFiberLength);
// The force-velocity multiplier at a normalised fibre velocity (lengthening
// positive), by inverting Thelen's velocity-of-force equation as OpenSim does.
double calcThelenForceVelocity(const Muscle& muscle, double activation, double activeForceLength, double normFiberVelocity);
// Thelen's equation: the normalised fibre velocity at which a * fal * fv is developed.
double calcThelenFiberVelocity(const Muscle& muscle, double activation, double activeForceLength, double force);

}  // namespace rtmsk
