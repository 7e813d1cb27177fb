#pragma once
// Inverse dynamics on the Simbody system the loader builds, as OpenSim's
// InverseDynamicsSolver does it: tau = M(q) q'' + C(q, q') + G(q) - J^T f_ext,
// from Simbody's residual-force computation with gravity and external loads as
// applied body forces. Also the 3D net joint loads (what each parent applies
// to its child through the joint) from a Newton-Euler pass over the bodies.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "external_loads.hpp"
#include "model.hpp"
#include "simbody_system.hpp"

namespace rtmsk {

// Force and moment that a joint's parent applies to its child, the moment
// taken about the joint centre (the origin of the joint's child-side frame).
struct JointLoad {
    Eigen::Vector3d forceInGround, momentInGround;
    Eigen::Vector3d forceInChild, momentInChild;  // expressed in the child body's frame
    Eigen::Vector3d centerInGround;
};

class InverseDynamicsSolver {
public:
    explicit InverseDynamicsSolver(const Model& model);

    // tau in model coordinate order (N m or N). Allocates nothing.
    void calcGeneralizedForces(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, const Eigen::VectorXd& qddot,
                               const std::vector<AppliedLoad>& loads, Eigen::VectorXd& tau);
    // Joint loads at the state of the last calcGeneralizedForces, one per joint (file order).
    void calcJointLoads(const std::vector<AppliedLoad>& loads, std::vector<JointLoad>& jointLoads);

    // OpenSim's output labels: coordinate name + "_moment" (rotational) or "_force".
    std::vector<std::string> getLabels() const;
    const Model& getModel() const { return model_; }

private:
    const Model& model_;
    SimbodySystem system_;
    SimTK::State state_;
    std::vector<int> coordinateU_;  // coordinate -> index into the state's u
    SimTK::Vector udot_, residual_, noMobilityForces_;
    SimTK::Vector_<SimTK::SpatialVec> bodyForces_, bodyAccelerations_;
    std::vector<SimTK::SpatialVec> netForce_;  // per model body, about the ground origin
    void applyLoads(const std::vector<AppliedLoad>& loads, SimTK::Vector_<SimTK::SpatialVec>& forces) const;
};

}  // namespace rtmsk
