#include "ik.hpp"

#include <cmath>

#include "error.hpp"

namespace rtmsk {

IkProblem::IkProblem(const Model& model, std::vector<MarkerTask> markerTasks, std::vector<CoordinateTask> coordinateTasks,
                     IkSettings settings)
    : model_(&model), markerTasks_(std::move(markerTasks)), settings_(settings) {
    if (!(settings_.accuracy > 0)) throw Error("IK accuracy must be positive");
    if (!(settings_.constraintWeight > 0)) throw Error("IK constraint weight must be positive (use inf for exact constraints)");
    const bool exact = std::isinf(settings_.constraintWeight);
    std::vector<char> dependent(model.getNumCoordinates(), 0);
    for (std::size_t k = 0; k < model.couplers.size(); ++k) {
        const auto& c = model.couplers[k];
        if (exact) {
            exactCouplers_.push_back(static_cast<int>(k));
            dependent[c.dependent] = 1;
        } else {
            penaltyCouplers_.push_back(static_cast<int>(k));
        }
    }
    for (int k : exactCouplers_)
        if (dependent[model.couplers[k].independent])
            throw Error("coupler '" + model.couplers[k].name + "': its independent coordinate is itself coupled; chained couplers are not supported");
    for (int c = 0; c < model.getNumCoordinates(); ++c)
        if (!model.coordinates[c].locked && !dependent[c]) variableCoordinate_.push_back(c);
    for (const auto& t : markerTasks_)
        if (t.marker < 0 || t.marker >= static_cast<int>(model.markers.size()) || !(t.weight >= 0))
            throw Error("invalid marker task");
    // OpenSim drops coordinate tasks on locked coordinates; so do we.
    for (const auto& t : coordinateTasks)
        if (!model.coordinates.at(t.coordinate).locked) coordinateTasks_.push_back(t);
    numResiduals_ = 3 * static_cast<int>(markerTasks_.size()) + static_cast<int>(coordinateTasks_.size()) +
                    static_cast<int>(penaltyCouplers_.size());
}

IkWorkspace::IkWorkspace(const IkProblem& p)
    : kin_(p.getModel()),
      q_(p.getModel().getDefaultQ()),
      qTrial_(q_),
      x_(p.getNumVariables()),
      xTrial_(p.getNumVariables()),
      residual_(p.getNumResiduals()),
      residualTrial_(p.getNumResiduals()),
      gradient_(p.getNumVariables()),
      step_(p.getNumVariables()),
      diag_(p.getNumVariables()),
      jacobianFull_(3, p.getModel().getNumCoordinates()),
      jacobian_(p.getNumResiduals(), p.getNumVariables()),
      hessian_(p.getNumVariables(), p.getNumVariables()),
      damped_(p.getNumVariables(), p.getNumVariables()),
      llt_(p.getNumVariables()),
      atBound_(p.getNumVariables(), 0) {
    jacobianTrial_.resize(p.getNumResiduals(), p.getNumVariables());
    couplerSlope_.resize(p.getModel().couplers.size());
    result_.q = q_;
    result_.markerError.resize(static_cast<Eigen::Index>(p.getMarkerTasks().size()));
}

void IkWorkspace::setWarmStart(const Eigen::VectorXd& q) {
    if (q.size() != q_.size()) throw Error("warm start has the wrong number of coordinates");
    q_ = q;
    hasWarmStart_ = true;
}

// The algorithm, as a friend of both problem and workspace.
struct IkAlgorithm {
    const IkProblem& p;
    IkWorkspace& ws;
    const Eigen::Matrix3Xd& obs;
    const Eigen::VectorXd& targets;
    double weightTotal = 0;

    double lower(int v) const {
        const auto& c = p.model_->coordinates[p.variableCoordinate_[v]];
        return c.clamped ? c.rangeMin : -std::numeric_limits<double>::infinity();
    }
    double upper(int v) const {
        const auto& c = p.model_->coordinates[p.variableCoordinate_[v]];
        return c.clamped ? c.rangeMax : std::numeric_limits<double>::infinity();
    }

    // q from the free variables, with exact couplers applied.
    void expand(const Eigen::VectorXd& x, Eigen::VectorXd& q) {
        for (int v = 0; v < p.getNumVariables(); ++v) q[p.variableCoordinate_[v]] = x[v];
        for (int k : p.exactCouplers_) {
            const auto& c = p.model_->couplers[k];
            const FunctionValue fv = c.function.calc(q[c.independent]);
            q[c.dependent] = fv.f;
            ws.couplerSlope_[k] = fv.df;
        }
    }

    // Residual and Jacobian at x; returns the objective 1/2 |r|^2.
    double evaluate(const Eigen::VectorXd& x, Eigen::VectorXd& q, Eigen::VectorXd& r, Eigen::MatrixXd& J) {
        const Model& model = *p.model_;
        expand(x, q);
        calcPositionKinematics(model, ws.kin_, q, true);
        J.setZero();
        const int nVar = p.getNumVariables();
        int row = 0;
        for (std::size_t i = 0; i < p.markerTasks_.size(); ++i, row += 3) {
            const MarkerTask& task = p.markerTasks_[i];
            const auto o = obs.col(static_cast<Eigen::Index>(i));
            if (!o.allFinite() || task.weight == 0) {
                r.segment<3>(row).setZero();
                continue;
            }
            const double s = std::sqrt(task.weight / weightTotal);
            const int body = model.markers[task.marker].body;
            const Eigen::Vector3d pos = calcMarkerLocation(model, ws.kin_, task.marker);
            r.segment<3>(row) = s * (pos - o);
            for (int c : model.coordinatesMovingBody[body]) ws.jacobianFull_.col(c).setZero();
            calcStationJacobian(model, ws.kin_, body, pos, ws.jacobianFull_);
            for (int k : p.exactCouplers_) {
                const auto& c = model.couplers[k];
                if (isMoving(body, c.dependent))
                    ws.jacobianFull_.col(c.independent) += ws.couplerSlope_[k] * ws.jacobianFull_.col(c.dependent);
            }
            for (int v = 0; v < nVar; ++v) {
                const int c = p.variableCoordinate_[v];
                if (isMoving(body, c) || dependsThroughCoupler(body, c))
                    J.block<3, 1>(row, v) = s * ws.jacobianFull_.col(c);
            }
        }
        for (std::size_t j = 0; j < p.coordinateTasks_.size(); ++j, ++row) {
            const CoordinateTask& t = p.coordinateTasks_[j];
            const double s = std::sqrt(t.weight);
            r[row] = s * (q[t.coordinate] - targets[static_cast<Eigen::Index>(j)]);
            addCoordinateDerivative(J, row, t.coordinate, s);
        }
        for (int k : p.penaltyCouplers_) {
            const auto& c = model.couplers[k];
            const FunctionValue fv = c.function.calc(q[c.independent]);
            const double s = std::sqrt(p.settings_.constraintWeight);
            r[row] = s * (q[c.dependent] - fv.f);
            addCoordinateDerivative(J, row, c.dependent, s);
            addCoordinateDerivative(J, row, c.independent, -s * fv.df);
            ++row;
        }
        return 0.5 * r.squaredNorm();
    }

    bool isMoving(int body, int coordinate) const {
        for (int c : p.model_->coordinatesMovingBody[body])
            if (c == coordinate) return true;
        return false;
    }
    bool dependsThroughCoupler(int body, int coordinate) const {
        for (int k : p.exactCouplers_) {
            const auto& c = p.model_->couplers[k];
            if (c.independent == coordinate && isMoving(body, c.dependent)) return true;
        }
        return false;
    }

    int variableOf(int coordinate) const {
        for (int v = 0; v < p.getNumVariables(); ++v)
            if (p.variableCoordinate_[v] == coordinate) return v;
        return -1;
    }

    // d(q_coordinate)/dx, scaled, into row `row`.
    void addCoordinateDerivative(Eigen::MatrixXd& J, int row, int coordinate, double scale) {
        const int v = variableOf(coordinate);
        if (v >= 0) {
            J(row, v) += scale;
            return;
        }
        for (int k : p.exactCouplers_) {
            const auto& c = p.model_->couplers[k];
            if (c.dependent != coordinate) continue;
            const int vi = variableOf(c.independent);
            if (vi >= 0) J(row, vi) += scale * ws.couplerSlope_[k];
        }
    }

    void fillMarkerErrors(IkFrameResult& res) {
        const Model& model = *p.model_;
        calcPositionKinematics(model, ws.kin_, res.q, false);
        double sumSq = 0, weighted = 0, maxErr = 0;
        int used = 0;
        for (std::size_t i = 0; i < p.markerTasks_.size(); ++i) {
            const auto o = obs.col(static_cast<Eigen::Index>(i));
            const MarkerTask& task = p.markerTasks_[i];
            if (!o.allFinite()) {
                res.markerError[static_cast<Eigen::Index>(i)] = std::numeric_limits<double>::quiet_NaN();
                continue;
            }
            const double e = (calcMarkerLocation(model, ws.kin_, task.marker) - o).norm();
            res.markerError[static_cast<Eigen::Index>(i)] = e;
            if (task.weight == 0) continue;
            sumSq += e * e;
            weighted += task.weight * e * e;
            maxErr = std::max(maxErr, e);
            ++used;
        }
        res.markersUsed = used;
        res.rmsError = used ? std::sqrt(sumSq / used) : std::numeric_limits<double>::quiet_NaN();
        res.maxError = used ? maxErr : std::numeric_limits<double>::quiet_NaN();
        res.weightedSquaredError = weighted;
    }

    const IkFrameResult& run() {
        const int nVar = p.getNumVariables();
        const IkSettings& set = p.settings_;
        weightTotal = 0;
        for (std::size_t i = 0; i < p.markerTasks_.size(); ++i)
            if (obs.col(static_cast<Eigen::Index>(i)).allFinite()) weightTotal += p.markerTasks_[i].weight;
        if (weightTotal <= 0) weightTotal = 1;  // no marker: only coordinate tasks act

        const bool firstFrame = !ws.hasWarmStart_;
        for (int v = 0; v < nVar; ++v) ws.x_[v] = std::clamp(ws.q_[p.variableCoordinate_[v]], lower(v), upper(v));
        double cost = evaluate(ws.x_, ws.q_, ws.residual_, ws.jacobian_);
        double lambda = firstFrame ? 1e-3 : 1e-9;
        double nu = 2;
        const int maxIter = firstFrame ? set.maxIterationsFirstFrame : set.maxIterations;
        bool converged = nVar == 0;
        int iter = 0;
        while (!converged && iter < maxIter) {
            ++iter;
            ws.hessian_.noalias() = ws.jacobian_.transpose() * ws.jacobian_;
            ws.gradient_.noalias() = ws.jacobian_.transpose() * ws.residual_;
            ws.damped_ = ws.hessian_;
            for (int v = 0; v < nVar; ++v) {
                const bool pushedOut = (ws.x_[v] <= lower(v) && ws.gradient_[v] > 0) || (ws.x_[v] >= upper(v) && ws.gradient_[v] < 0);
                ws.atBound_[v] = pushedOut;
                ws.damped_(v, v) += lambda * std::max(ws.hessian_(v, v), 1e-12) + 1e-14;
            }
            for (int v = 0; v < nVar; ++v)
                if (ws.atBound_[v]) {
                    ws.damped_.row(v).setZero();
                    ws.damped_.col(v).setZero();
                    ws.damped_(v, v) = 1;
                }
            ws.step_ = -ws.gradient_;
            for (int v = 0; v < nVar; ++v)
                if (ws.atBound_[v]) ws.step_[v] = 0;
            ws.llt_.compute(ws.damped_);
            ws.llt_.solveInPlace(ws.step_);
            for (int v = 0; v < nVar; ++v) ws.xTrial_[v] = std::clamp(ws.x_[v] + ws.step_[v], lower(v), upper(v));
            ws.step_ = ws.xTrial_ - ws.x_;
            const double stepMax = ws.step_.lpNorm<Eigen::Infinity>();
            const double trialCost = evaluate(ws.xTrial_, ws.qTrial_, ws.residualTrial_, ws.jacobianTrial_);
            const double predicted = -(ws.gradient_.dot(ws.step_) + 0.5 * ws.step_.dot(ws.hessian_ * ws.step_));
            if (trialCost <= cost) {
                const double rho = predicted > 0 ? (cost - trialCost) / predicted : 1.0;
                ws.x_.swap(ws.xTrial_);
                ws.q_.swap(ws.qTrial_);
                ws.residual_.swap(ws.residualTrial_);
                ws.jacobian_.swap(ws.jacobianTrial_);
                cost = trialCost;
                lambda *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
                lambda = std::max(lambda, 1e-12);
                nu = 2;
                if (stepMax < set.accuracy) converged = true;
            } else {
                // No decrease: either at the optimum to rounding, or the step was too long.
                if (stepMax < 1e-3 * set.accuracy) converged = true;
                lambda *= nu;
                nu *= 2;
                if (lambda > 1e16) break;
            }
        }
        // Re-evaluate at the accepted point so q and the errors match exactly.
        expand(ws.x_, ws.q_);
        IkFrameResult& res = ws.result_;
        res.q = ws.q_;
        res.iterations = iter;
        res.converged = converged;
        res.objective = cost;
        fillMarkerErrors(res);
        ws.hasWarmStart_ = true;
        return res;
    }
};

const IkFrameResult& solveIkFrame(const IkProblem& problem, IkWorkspace& ws, const Eigen::Matrix3Xd& observations,
                                  const Eigen::VectorXd& coordinateTargets) {
    if (observations.cols() != static_cast<Eigen::Index>(problem.getMarkerTasks().size()))
        throw Error("IK frame has " + std::to_string(observations.cols()) + " marker columns, the problem has " +
                    std::to_string(problem.getMarkerTasks().size()) + " marker tasks");
    if (coordinateTargets.size() != static_cast<Eigen::Index>(problem.getCoordinateTasks().size()))
        throw Error("IK frame has the wrong number of coordinate targets");
    IkAlgorithm algo{problem, ws, observations, coordinateTargets};
    return algo.run();
}

}  // namespace rtmsk
