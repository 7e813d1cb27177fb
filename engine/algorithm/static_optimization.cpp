#include "algorithm/static_optimization.hpp"

#include <algorithm>
#include <cmath>

#include "common/check.hpp"
#include "common/error.hpp"
#include "multibody/geometry_path.hpp"
#include "multibody/muscle_model.hpp"
#include "multibody/passive_force.hpp"

namespace rtmsk {

StaticOptimizationProblem::StaticOptimizationProblem(const Model& model, std::vector<Actuator> reserves,
                                                     StaticOptimizationSettings settings)
    : model_(&model), reserves_(std::move(reserves)), settings_(settings) {
    if (!(settings_.activationExponent > 1))
        throw Error("static optimisation: the activation exponent must be greater than 1 (it is " +
                    std::to_string(settings_.activationExponent) + ")");
    if (!model.couplers.empty())
        throw Error("static optimisation of a model with coordinate couplers is not supported yet (" + model.sourceFile + ")");
    for (const auto& r : reserves_) {
        const int nb = static_cast<int>(model.bodies.size());
        if (r.kind == Actuator::Kind::Coordinate && (r.coordinate < 0 || r.coordinate >= model.getNumCoordinates()))
            throw Error("coordinate actuator '" + r.name + "' has no coordinate");
        const bool bodiesBound = r.body >= 0 && r.body < nb && (r.kind != Actuator::Kind::Torque || (r.bodyB >= 0 && r.bodyB < nb));
        if (r.kind != Actuator::Kind::Coordinate && !bodiesBound)
            throw Error("actuator '" + r.name + "' names a body the model does not have");
        if (!(r.optimalForce > 0)) throw Error("actuator '" + r.name + "' needs a positive optimal force");
        if (r.minControl > r.maxControl) throw Error("actuator '" + r.name + "': min_control exceeds max_control");
    }
    for (const auto& m : model.muscles) {
        if (m.path < 0) throw Error("muscle '" + m.name + "' has no path");
        // Another class's curves are neither: refused, never approximated.
        if (settings_.useMusclePhysiology && m.type != "Thelen2003Muscle" && m.type != "Millard2012EquilibriumMuscle")
            throw Error("muscle '" + m.name + "' is a " + m.type + ": static optimisation with use_muscle_physiology supports " +
                        "Thelen2003Muscle and Millard2012EquilibriumMuscle only so far (" + model.sourceFile + ")");
    }
    for (int c = 0; c < model.getNumCoordinates(); ++c)
        if (!model.coordinates[static_cast<std::size_t>(c)].locked) rows_.push_back(c);
}

std::vector<std::string> StaticOptimizationProblem::getActuatorNames() const {
    std::vector<std::string> names;
    for (const auto& m : model_->muscles) names.push_back(m.name);
    for (const auto& r : reserves_) names.push_back(r.name);
    return names;
}

StaticOptimizationWorkspace::StaticOptimizationWorkspace(const StaticOptimizationProblem& p) : kinematics(p.getModel()) {
    const auto n = static_cast<Eigen::Index>(p.getConstrainedCoordinates().size());
    const auto m = static_cast<Eigen::Index>(p.getNumActuators());
    B.setZero(n, m);
    unitForce.setZero(m);
    lower.resize(m);
    upper.resize(m);
    x.setZero(m);
    y.setZero(m);
    slope.setZero(m);
    target.setZero(n);
    lambda.setZero(n);
    residual.setZero(n);
    direction.setZero(n);
    trialLambda.setZero(n);
    momentArms.setZero(p.getModel().getNumCoordinates());
    H.setZero(n, n);
    // Sized by a first factorisation (LDLT(n) would leave its status unset, and copying it reads that).
    factor.compute(Eigen::MatrixXd::Identity(n, n));
    const auto& muscles = p.getModel().muscles;
    for (std::size_t i = 0; i < muscles.size(); ++i) {
        lower[static_cast<Eigen::Index>(i)] = muscles[i].minControl;
        upper[static_cast<Eigen::Index>(i)] = muscles[i].maxControl;
    }
    for (std::size_t k = 0; k < p.getReserves().size(); ++k) {
        const auto j = static_cast<Eigen::Index>(muscles.size() + k);
        lower[j] = p.getReserves()[k].minControl;
        upper[j] = p.getReserves()[k].maxControl;
    }
}

struct StaticOptimizationSolver {
    StaticOptimizationWorkspace& ws;
    double exponent;

    // x_i(lambda): the minimiser of |x|^p - y x over the bounds, and dx/dy (0 when clamped).
    void updatePrimal(const Eigen::VectorXd& lambda) {
        ws.y.noalias() = ws.B.transpose() * lambda;
        for (Eigen::Index i = 0; i < ws.y.size(); ++i) {
            const double y = ws.y[i];
            double x, dxdy;
            if (exponent == 2) {
                x = 0.5 * y;
                dxdy = 0.5;
            } else {
                const double m = std::pow(std::abs(y) / exponent, 1.0 / (exponent - 1));
                x = y < 0 ? -m : m;
                dxdy = m > 0 ? m / ((exponent - 1) * std::abs(y)) : 0.0;
            }
            if (x <= ws.lower[i]) x = ws.lower[i], dxdy = 0;
            else if (x >= ws.upper[i]) x = ws.upper[i], dxdy = 0;
            ws.x[i] = x;
            ws.slope[i] = dxdy;
        }
    }

    // ws.factor := LDLT of the dual's generalized Hessian B diag(slope) B^T,
    // regularised by 1e-14 of its largest diagonal.
    void factorDualHessian() {
        ws.H.setZero();
        for (Eigen::Index j = 0; j < ws.x.size(); ++j)
            if (ws.slope[j] > 0) ws.H.selfadjointView<Eigen::Lower>().rankUpdate(ws.B.col(j), ws.slope[j]);
        ws.H.diagonal().array() += 1e-14 * std::max(1.0, ws.H.diagonal().maxCoeff());
        ws.factor.compute(ws.H.selfadjointView<Eigen::Lower>());
    }

    double calcObjective() const {
        double f = 0;
        for (Eigen::Index i = 0; i < ws.x.size(); ++i) f += exponent == 2 ? ws.x[i] * ws.x[i] : std::pow(std::abs(ws.x[i]), exponent);
        return f;
    }

    // The dual function at lambda (after updatePrimal(lambda)): min over x of the Lagrangian.
    double calcDual(const Eigen::VectorXd& lambda, const Eigen::VectorXd& tau) const {
        return calcObjective() - ws.y.dot(ws.x) + lambda.dot(tau);
    }
};

StaticOptimizationStatus solveStaticOptimization(const StaticOptimizationProblem& p, StaticOptimizationWorkspace& ws, const Eigen::VectorXd& q,
                                                 const Eigen::VectorXd& qdot, const Eigen::VectorXd& tauAll, Eigen::Ref<Eigen::VectorXd> x,
                                                 Eigen::Ref<Eigen::VectorXd> forces) {
    const Model& model = p.getModel();
    const int nq = model.getNumCoordinates();
    checkSize("solveStaticOptimization", "q", q.size(), nq);
    checkSize("solveStaticOptimization", "qdot", qdot.size(), nq);
    checkSize("solveStaticOptimization", "tau", tauAll.size(), nq);
    checkSize("solveStaticOptimization", "x", x.size(), p.getNumActuators());
    checkSize("solveStaticOptimization", "forces", forces.size(), p.getNumActuators());
    checkSize("solveStaticOptimization", "the workspace's actuators", ws.x.size(), p.getNumActuators());
    const auto& rows = p.getConstrainedCoordinates();
    const auto n = static_cast<Eigen::Index>(rows.size());
    const auto nm = static_cast<Eigen::Index>(model.muscles.size());
    // The constraint matrix: each muscle's force per unit activation along its moment arms.
    calcPositionKinematics(model, ws.kinematics, q, true);
    for (Eigen::Index j = 0; j < nm; ++j) {
        const Muscle& muscle = model.muscles[static_cast<std::size_t>(j)];
        const double length =
            calcPathLengthAndMomentArms(model, model.paths[static_cast<std::size_t>(muscle.path)], ws.kinematics, q, ws.momentArms);
        const double speed = -ws.momentArms.dot(qdot);
        ws.unitForce[j] = p.getSettings().useMusclePhysiology ? calcRigidTendonFiber(muscle, length, speed, 1.0).activeForce
                                                              : muscle.maxIsometricForce;
        for (Eigen::Index r = 0; r < n; ++r) ws.B(r, j) = ws.unitForce[j] * ws.momentArms[rows[static_cast<std::size_t>(r)]];
    }
    for (std::size_t k = 0; k < p.getReserves().size(); ++k) {
        const Actuator& a = p.getReserves()[k];
        const auto j = nm + static_cast<Eigen::Index>(k);
        ws.unitForce[j] = a.optimalForce;
        // The reserve's generalized force per unit control, into momentArms' storage.
        Eigen::VectorXd& g = ws.momentArms;
        g.setZero();
        addActuatorGeneralizedForce(model, ws.kinematics, a, 1.0, g);
        for (Eigen::Index r = 0; r < n; ++r) ws.B(r, j) = ws.unitForce[j] * g[rows[static_cast<std::size_t>(r)]];
    }
    // What the actuators must supply: the model's own passive forces act too.
    ws.momentArms = tauAll;
    for (const CoordinateLimitForce& f : model.limitForces) ws.momentArms[f.coordinate] -= calcCoordinateLimitForce(f, q[f.coordinate], qdot[f.coordinate]);
    for (Eigen::Index r = 0; r < n; ++r) ws.target[r] = ws.momentArms[rows[static_cast<std::size_t>(r)]];
    const Eigen::VectorXd& target = ws.target;

    StaticOptimizationSolver solver{ws, p.getSettings().activationExponent};
    const double scale = std::max(1.0, target.cwiseAbs().maxCoeff());
    if (!ws.warm) {
        // Cold: start from the multipliers of the problem without bounds and
        // with exponent 2 (B B^T lambda / 2 = target), not from zero: there
        // every muscle sits at its minimum, the dual has no curvature along a
        // coordinate no reserve serves (arm26 has none), and Newton's first
        // step is unbounded.
        ws.slope.setConstant(0.5);  // dx/dy of every actuator there; updatePrimal overwrites it
        solver.factorDualHessian();
        ws.lambda = ws.factor.solve(target);
        if (!ws.lambda.allFinite()) ws.lambda.setZero();
    }
    StaticOptimizationStatus status;
    for (status.iterations = 0;; ++status.iterations) {
        solver.updatePrimal(ws.lambda);
        ws.residual.noalias() = target - ws.B * ws.x;
        status.residual = ws.residual.cwiseAbs().maxCoeff();
        if (!(status.residual > p.getSettings().tolerance * scale)) {
            status.converged = std::isfinite(status.residual);
            break;
        }
        if (status.iterations >= p.getSettings().maxIterations) break;
        solver.factorDualHessian();
        // Armijo backtracking on the concave dual; the direction solves H d = residual.
        const double dual0 = solver.calcDual(ws.lambda, target);
        ws.direction = ws.factor.solve(ws.residual);
        const double ascent = ws.residual.dot(ws.direction);
        double t = 1;
        for (int halving = 0; halving < 40; ++halving, t *= 0.5) {
            ws.trialLambda = ws.lambda + t * ws.direction;
            solver.updatePrimal(ws.trialLambda);
            if (solver.calcDual(ws.trialLambda, target) >= dual0 + 1e-4 * t * ascent) break;
        }
        ws.lambda = ws.trialLambda;
    }
    ws.warm = status.converged;
    status.objective = solver.calcObjective();
    x = ws.x;
    forces = ws.x.cwiseProduct(ws.unitForce);
    return status;
}

}  // namespace rtmsk
