#pragma once
// Static optimisation as OpenSim's StaticOptimization defines it, per frame:
//   min_x  sum_i |x_i|^p                        (p: the activation exponent)
//   s.t.   sum_i x_i * F_i * r_i(q) = tau        (every free coordinate)
//          lb_i <= x_i <= ub_i                   (min/max control)
// x holds the muscles' activations, then the reserves' controls. F_i is a
// muscle's active force at full activation with an inextensible tendon
// (use_muscle_physiology: force-length, force-velocity, pennation; else its
// maximum isometric force), r_i its moment arms; a reserve's F is its
// optimal force and r the generalized force of its unit load. tau is
// what inverse dynamics asks of the actuators (external loads and gravity
// included) less what the model's passive forces (CoordinateLimitForce)
// supply, so matching it is OpenSim's acceleration matching. As in
// OpenSim 4, passive fibre force is not applied (SO overrides each muscle's
// force with x_i * F_i). Refused, by name: muscles of other classes than
// Thelen2003Muscle and Millard2012EquilibriumMuscle when muscle physiology
// is on, coordinate couplers (not computed yet).
//
// Solver: the problem is separable and strictly convex in x, so its dual in
// the multipliers lambda (one per coordinate) is concave and smooth; each
// x_i(lambda) = clamp of the unconstrained minimiser of |x|^p - (B^T lambda)_i x.
// Semismooth Newton on the dual with an Armijo line search: the generalised
// Hessian is B D B^T over the unclamped actuators. Warm-started from the
// previous frame's multipliers; converges in a few steps; exact to rounding
// rather than to an optimiser tolerance.
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <string>
#include <vector>

#include "multibody/actuator.hpp"
#include "multibody/kinematics.hpp"
#include "multibody/model.hpp"

namespace rtmsk {

struct StaticOptimizationSettings {
    double activationExponent = 2;
    bool useMusclePhysiology = true;
    int maxIterations = 100;
    double tolerance = 1e-9;  // constraint residual, relative to max(1, |tau|)
};

// Immutable: shared by every worker.
class StaticOptimizationProblem {
public:
    // The reserves bound to the model (bindActuator).
    StaticOptimizationProblem(const Model& model, std::vector<Actuator> reserves, StaticOptimizationSettings settings);
    const Model& getModel() const { return *model_; }
    const std::vector<Actuator>& getReserves() const { return reserves_; }
    const StaticOptimizationSettings& getSettings() const { return settings_; }
    int getNumActuators() const { return static_cast<int>(model_->muscles.size() + reserves_.size()); }
    // Muscles, then reserves: the order of x and of OpenSim's output columns.
    std::vector<std::string> getActuatorNames() const;
    const std::vector<int>& getConstrainedCoordinates() const { return rows_; }

private:
    const Model* model_;
    std::vector<Actuator> reserves_;
    StaticOptimizationSettings settings_;
    std::vector<int> rows_;  // coordinates whose generalized force is matched (not locked)
    friend class StaticOptimizationWorkspace;
    friend struct StaticOptimizationSolver;
};

struct StaticOptimizationStatus {
    bool converged = false;
    int iterations = 0;
    double residual = 0;   // largest |B x - tau| over the matched coordinates (N or N m)
    double objective = 0;  // sum |x_i|^p
};

// Per worker: everything a frame needs, sized once.
class StaticOptimizationWorkspace {
public:
    explicit StaticOptimizationWorkspace(const StaticOptimizationProblem& problem);
    KinematicsData kinematics;
    Eigen::MatrixXd B;           // matched coordinates x actuators: generalized force per unit x
    Eigen::VectorXd unitForce;   // per actuator: force per unit x (N, or N m for a reserve)
    Eigen::VectorXd lower, upper, x, y, slope;            // per actuator
    Eigen::VectorXd target, lambda, residual, direction, trialLambda;  // per matched coordinate
    Eigen::VectorXd momentArms;                           // per model coordinate: one muscle's, or one reserve's generalized force
    Eigen::MatrixXd H;
    Eigen::LDLT<Eigen::MatrixXd> factor;
    bool warm = false;  // lambda holds the previous frame's multipliers
};

// [rt] One frame: q and qdot give the muscles' lengths, speeds and moment
// arms; tau is the generalized force inverse dynamics requires (all the
// model's coordinates). Writes x (activations, then reserve controls) and
// the actuator forces (N; N m for a rotational reserve). Allocates nothing.
StaticOptimizationStatus solveStaticOptimization(const StaticOptimizationProblem& problem, StaticOptimizationWorkspace& ws,
                                                 const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, const Eigen::VectorXd& tau,
                                                 Eigen::Ref<Eigen::VectorXd> x, Eigen::Ref<Eigen::VectorXd> forces);

}  // namespace rtmsk
