#pragma once
// The model's passive forces that are neither muscles nor actuators, as
// OpenSim applies them: they act in every dynamics computation, so what the
// actuators must supply is inverse dynamics minus their generalized force.
#include "multibody/model.hpp"

namespace rtmsk {

// OpenSim's CoordinateLimitForce::calcLimitForce: the generalized force on
// its coordinate (N m or N). [rt]
double calcCoordinateLimitForce(const CoordinateLimitForce& force, double q, double qdot);

// Its stored elastic energy (J), as OpenSim records it next to the force.
double calcCoordinateLimitPotentialEnergy(const CoordinateLimitForce& force, double q);

}  // namespace rtmsk
