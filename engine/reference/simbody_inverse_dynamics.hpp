#pragma once
// Reference inverse dynamics through Simbody, exactly as OpenSim's
// InverseDynamicsSolver computes it: calcResidualForceIgnoringConstraints with
// gravity and the external loads as applied body forces. It allocates inside
// Simbody on every call, so the real-time path uses InverseDynamicsSolver
// (our own recursion); this one is the independent check in tests and the
// baseline in bench_id.
#include <Eigen/Core>
#include <vector>

#include "multibody/loads.hpp"
#include "multibody/model.hpp"
#include "reference/simbody_system.hpp"

namespace rtmsk {

class SimbodyInverseDynamics {
public:
    explicit SimbodyInverseDynamics(const Model& model);
    void calcGeneralizedForces(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, const Eigen::VectorXd& qddot,
                               const std::vector<AppliedLoad>& loads, Eigen::VectorXd& tau);

private:
    const Model& model_;
    SimbodySystem system_;
    SimTK::State state_;
    std::vector<int> coordinateU_;
    SimTK::Vector udot_, residual_, noMobilityForces_;
    SimTK::Vector_<SimTK::SpatialVec> bodyForces_;
    void applyLoads(const std::vector<AppliedLoad>& loads, SimTK::Vector_<SimTK::SpatialVec>& forces) const;
};

}  // namespace rtmsk
