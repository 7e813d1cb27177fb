#include "algorithm/ik/ik.hpp"

#include <algorithm>
#include <cmath>

#include "common/check.hpp"
#include "common/error.hpp"

namespace rtmsk {

IkProblem::IkProblem(const Model& model, std::vector<MarkerTask> markerTasks, std::vector<CoordinateTask> coordinateTasks,
                     IkSettings settings, std::vector<OrientationTask> orientationTasks)
    : model_(&model), markerTasks_(std::move(markerTasks)), settings_(settings), orientationTasks_(std::move(orientationTasks)) {
    if (!(settings_.accuracy > 0)) throw Error("IK accuracy must be positive");
    if (!(settings_.constraintWeight > 0)) throw Error("IK constraint weight must be positive (use inf for exact constraints)");
    const bool exact = std::isinf(settings_.constraintWeight);
    const int nq = model.getNumCoordinates();
    std::vector<char> dependent(nq, 0);
    for (std::size_t k = 0; k < model.couplers.size(); ++k) {
        if (exact) {
            exactCouplers_.push_back(static_cast<int>(k));
            dependent[model.couplers[k].dependent] = 1;
        } else {
            penaltyCouplers_.push_back(static_cast<int>(k));
        }
    }
    for (int k : exactCouplers_)
        if (dependent[model.couplers[k].independent])
            throw Error("coupler '" + model.couplers[k].name +
                        "': its independent coordinate is itself coupled; chained couplers are not supported");
    coordinateVariable_.assign(nq, -1);
    for (int c = 0; c < nq; ++c)
        if (!model.coordinates[c].locked && !dependent[c]) {
            coordinateVariable_[c] = static_cast<int>(variableCoordinate_.size());
            variableCoordinate_.push_back(c);
        }
    for (const auto& t : markerTasks_)
        if (t.marker < 0 || t.marker >= static_cast<int>(model.markers.size()) || !(t.weight >= 0))
            throw Error("invalid marker task");
    // OpenSim drops coordinate tasks on locked coordinates; so do we.
    for (const auto& t : coordinateTasks)
        if (!model.coordinates.at(t.coordinate).locked) coordinateTasks_.push_back(t);

    for (const auto& t : orientationTasks_)
        if (t.imu < 0 || t.imu >= static_cast<int>(model.imus.size()) || !(t.weight >= 0)) throw Error("invalid orientation task");
    coordinateSource_.assign(nq, {-1, -1});
    coordinateBody_.assign(nq, 0);
    for (int c = 0; c < nq; ++c) {
        if (const auto d = derivativeOf(c); !d.empty()) coordinateSource_[c] = d.front();
        coordinateBody_[c] = model.joints[static_cast<std::size_t>(model.coordinates[c].joint)].childBody;
    }
    std::vector<char> bodyObserved(model.bodies.size(), 0);
    for (const auto& t : markerTasks_)
        if (t.weight > 0) bodyObserved[static_cast<std::size_t>(model.markers[static_cast<std::size_t>(t.marker)].body)] = 1;
    for (const auto& t : orientationTasks_)
        if (t.weight > 0) bodyObserved[static_cast<std::size_t>(model.imus[static_cast<std::size_t>(t.imu)].body)] = 1;
    for (auto it = model.jointOrder.rbegin(); it != model.jointOrder.rend(); ++it) {  // children before parents
        const Joint& joint = model.joints[static_cast<std::size_t>(*it)];
        if (bodyObserved[static_cast<std::size_t>(joint.childBody)]) bodyObserved[static_cast<std::size_t>(joint.parentBody)] = 1;
    }
    const auto isJointObserved = [&](int joint) {
        return bodyObserved[static_cast<std::size_t>(model.joints[static_cast<std::size_t>(joint)].childBody)] != 0;
    };
    for (int j : model.jointOrder)
        if (isJointObserved(j)) observedJoints_.push_back(j);
    const auto isObserved = [&](int coordinate) { return isJointObserved(model.coordinates[static_cast<std::size_t>(coordinate)].joint); };
    for (int c = 0; c < nq; ++c) {
        if (coordinateSource_[c].variable < 0 || !isObserved(c)) continue;
        const Joint& own = model.joints[static_cast<std::size_t>(model.coordinates[c].joint)];
        for (int a : own.coordinates) {
            if (a == c) break;  // the same joint's earlier coordinates: each such pair once
            if (coordinateSource_[a].variable >= 0) coordinatePairs_.push_back({a, c, true});
        }
        model.forEachCoordinateMoving(own.parentBody, [&](int a) {
            if (coordinateSource_[a].variable >= 0) coordinatePairs_.push_back({a, c, false});
        });
        coordinatePairs_.push_back({c, c, true});
    }
    const auto moves = [&](int coordinate) { return coordinate >= 0 && coordinateSource_[coordinate].variable >= 0; };
    for (int j = 0; j < static_cast<int>(model.joints.size()); ++j) {
        if (!isJointObserved(j)) continue;
        const auto& axes = model.joints[static_cast<std::size_t>(j)].axes;
        for (int k = 0; k < static_cast<int>(axes.size()); ++k) {
            const TransformAxis& axisK = axes[static_cast<std::size_t>(k)];
            if (!moves(axisK.coordinate)) continue;
            movingAxes_.push_back({j, k, axisK.coordinate});
            if (!axisK.isRotation) continue;
            for (int i = k; i < static_cast<int>(axes.size()); ++i) {
                const TransformAxis& axisI = axes[static_cast<std::size_t>(i)];
                if (axisI.isRotation && moves(axisI.coordinate)) jointAxisPairs_.push_back({j, k, i, axisK.coordinate, axisI.coordinate});
            }
        }
    }
    const int nVar = getNumVariables();
    hessianPattern_.assign(static_cast<std::size_t>(nVar), std::vector<char>(static_cast<std::size_t>(nVar), 0));
    const auto couple = [&](int a, int b) {
        hessianPattern_[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)] = 1;
        hessianPattern_[static_cast<std::size_t>(b)][static_cast<std::size_t>(a)] = 1;
    };
    for (int v = 0; v < nVar; ++v) couple(v, v);
    for (const auto& [a, c, inOneJoint] : coordinatePairs_) couple(coordinateSource_[a].variable, coordinateSource_[c].variable);
    for (int k : penaltyCouplers_)
        for (const auto& a : derivativeOf(model.couplers[k].dependent))
            for (const auto& b : derivativeOf(model.couplers[k].independent)) couple(a.variable, b.variable);
    std::vector<int> depth(model.bodies.size(), 0);
    for (int j : model.jointOrder)
        depth[static_cast<std::size_t>(model.joints[static_cast<std::size_t>(j)].childBody)] =
            depth[static_cast<std::size_t>(model.joints[static_cast<std::size_t>(j)].parentBody)] + 1;
    const auto variableDepth = [&](int v) { return depth[static_cast<std::size_t>(coordinateBody_[static_cast<std::size_t>(variableCoordinate_[static_cast<std::size_t>(v)])])]; };
    for (int v = 0; v < nVar; ++v) eliminationOrder_.push_back(v);
    std::stable_sort(eliminationOrder_.begin(), eliminationOrder_.end(), [&](int a, int b) { return variableDepth(a) > variableDepth(b); });
}

std::vector<IkProblem::ScalarRowEntry> IkProblem::derivativeOf(int coordinate) const {
    if (coordinateVariable_[coordinate] >= 0) return {{coordinateVariable_[coordinate], -1}};
    for (int k : exactCouplers_) {
        const auto& c = model_->couplers[k];
        if (c.dependent == coordinate && coordinateVariable_[c.independent] >= 0) return {{coordinateVariable_[c.independent], k}};
    }
    return {};  // locked, or coupled to a locked coordinate: constant
}

IkWorkspace::IkWorkspace(const IkProblem& p)
    : current_(p.getModel()),
      trial_(p.getModel()),
      bodySums_(p.getModel().bodies.size()),
      twistAngular_(3, p.getModel().getNumCoordinates()),
      twistLinear_(3, p.getModel().getNumCoordinates()),
      x_(p.getNumVariables()),
      xTrial_(p.getNumVariables()),
      gradient_(p.getNumVariables()),
      step_(p.getNumVariables()),
      hessianStep_(p.getNumVariables()),
      hessian_(p.getNumVariables(), p.getNumVariables()),
      damping_(p.getNumVariables()),
      cholesky_(p.hessianPattern_, p.eliminationOrder_),
      atBound_(p.getNumVariables(), 0),
      markerPresent_(p.getMarkerTasks().size(), 0),
      orientationPresent_(p.getOrientationTasks().size(), 0),
      startQ_(p.getModel().getDefaultQ()),
      previousQ_(p.getModel().getDefaultQ()),
      lastPresent_(p.getMarkerTasks().size() + p.getOrientationTasks().size(), 0),
      defaultQ_(p.getModel().getDefaultQ()),
      residuals_(p.getMarkerTasks().size(), 0.0),
      markerScale_(p.getMarkerTasks().size(), 0.0),
      markerWeightFactor_(p.getMarkerTasks().size(), 1.0),
      outlierCounts_(p.getMarkerTasks().size(), 0) {
    for (const auto& t : p.getCoordinateTasks()) {
        scalarRows_.push_back(p.derivativeOf(t.coordinate));
        dependentEntries_.push_back(static_cast<int>(scalarRows_.back().size()));
    }
    for (int k : p.penaltyCouplers_) {
        auto row = p.derivativeOf(p.getModel().couplers[k].dependent);
        dependentEntries_.push_back(static_cast<int>(row.size()));
        const auto ind = p.derivativeOf(p.getModel().couplers[k].independent);
        row.insert(row.end(), ind.begin(), ind.end());
        scalarRows_.push_back(row);
    }
    for (Linearization* lin : {&current_, &trial_}) {
        lin->markerPosition.assign(p.getMarkerTasks().size(), Eigen::Vector3d::Zero());
        lin->markerResidual.assign(p.getMarkerTasks().size(), Eigen::Vector3d::Zero());
        lin->orientationResidual.assign(p.getOrientationTasks().size(), Eigen::Vector3d::Zero());
        lin->orientationToError.assign(p.getOrientationTasks().size(), Eigen::Matrix3d::Zero());
        lin->scalarResidual.resize(static_cast<Eigen::Index>(scalarRows_.size()));
        lin->scalarCoefficient.assign(scalarRows_.size(), {0.0, 0.0});
        lin->scalarCurvature.assign(scalarRows_.size(), {-1, 0.0});
        lin->q = p.getModel().getDefaultQ();
        lin->couplerSlope.assign(p.getModel().couplers.size(), 0.0);
        lin->couplerCurvature.assign(p.getModel().couplers.size(), 0.0);
    }
    result_.q = current_.q;
    result_.markerError.resize(static_cast<Eigen::Index>(p.getMarkerTasks().size()));
    result_.orientationError.resize(static_cast<Eigen::Index>(p.getOrientationTasks().size()));
}

bool IkWorkspace::offerWarmStart(const double* q, double time) {
    if (!(time <= frameTime_)) return false;  // after the frame (or no frame time set): no start for it
    // Its own last solution stays when it is the more recent, unless it lies after this frame (a looped replay began again).
    if (hasWarmStart_ && !(time > lastTime_) && !(lastTime_ > frameTime_)) return false;
    current_.q = Eigen::Map<const Eigen::VectorXd>(q, current_.q.size());  // sized alike: no allocation
    hasWarmStart_ = true;
    lastTime_ = time;
    previousTime_ = std::numeric_limits<double>::quiet_NaN();  // no line through another solver's pose and this one's older
    lastMatchedPrevious_ = false;
    return true;
}

namespace {

// log(R) as a rotation vector, and d log(R exp(phi)) / d phi at phi = 0
// (the inverse right Jacobian of SO(3)).
void calcRotationLog(const Eigen::Matrix3d& R, Eigen::Vector3d& theta, Eigen::Matrix3d& inverseRightJacobian) {
    const Eigen::AngleAxisd aa(R);
    const double angle = aa.angle();
    theta = angle * aa.axis();
    Eigen::Matrix3d K;
    K << 0, -theta.z(), theta.y(), theta.z(), 0, -theta.x(), -theta.y(), theta.x(), 0;
    const double c = angle < 1e-4 ? 1.0 / 12 + angle * angle / 720 : 1 / (angle * angle) - (1 + std::cos(angle)) / (2 * angle * std::sin(angle));
    inverseRightJacobian = Eigen::Matrix3d::Identity() + 0.5 * K + c * K * K;
}

}  // namespace

// A Gauss-Newton Hessian J^T J depends on the pose only, and changes by the
// order of the distance moved; in a frame's last iterations, each moving the
// pose by 1e-4 rad or less, the factor of one a few iterations back steers as
// well (the iteration converges to the same point, where the gradient
// vanishes, at a rate that differs by that relative change) and saves forming
// and factoring one. Only while the damping is Gauss-Newton's (kReuseLambda).
constexpr double kReuseDistance = 1e-3;  // rad or m, summed over the steps since the factor was formed
constexpr double kReuseLambda = 1e-6;
constexpr double kReuseContraction = 0.25;  // the step an old factor gives, at most, relative to the step before
// And only where the markers determine every variable: a direction they
// barely do (the smallest pivot ratio of the factor, about 1e-9 with 14 of
// Rajagopal's markers, 1e-2 with all of them or any of gait2392's) turns a
// little change of the Hessian into a large one of the step.
constexpr double kReuseDetermined = 1e-5;

struct IkAlgorithm {
    using Linearization = IkWorkspace::Linearization;
    const IkProblem& p;
    IkWorkspace& ws;
    const Eigen::Matrix3Xd& obs;
    const Eigen::VectorXd& targets;
    const std::vector<Eigen::Matrix3d>* orientations;  // per orientation task
    double orientationWeightTotal = 0;
    // This frame may take Newton steps, and one was refused (see IkSettings::newtonHessian).
    bool newtonAllowed = false, newtonRefused = false;

    double lower(int v) const {
        const auto& c = p.model_->coordinates[p.variableCoordinate_[v]];
        return c.clamped ? c.rangeMin : -std::numeric_limits<double>::infinity();
    }
    double upper(int v) const {
        const auto& c = p.model_->coordinates[p.variableCoordinate_[v]];
        return c.clamped ? c.rangeMax : std::numeric_limits<double>::infinity();
    }

    // q from the free variables, with exact couplers applied.
    void expand(const Eigen::VectorXd& x, Linearization& lin) {
        for (int v = 0; v < p.getNumVariables(); ++v) lin.q[p.variableCoordinate_[v]] = x[v];
        for (int k : p.exactCouplers_) {
            const auto& c = p.model_->couplers[k];
            const FunctionValue fv = c.function.calc(lin.q[c.independent]);
            lin.q[c.dependent] = fv.f;
            lin.couplerSlope[k] = fv.df;
            lin.couplerCurvature[k] = fv.ddf;
        }
    }

    double coefficient(const IkProblem::ScalarRowEntry& e, const Linearization& lin) const {
        return e.coupler < 0 ? 1.0 : lin.couplerSlope[e.coupler];
    }

    // Residuals at x and what their Jacobian is made of; returns 1/2 |r|^2.
    double linearize(const Eigen::VectorXd& x, Linearization& lin) {
        const Model& model = *p.model_;
        expand(x, lin);
        lin.kin.recordAxisRates = newtonAllowed && !newtonRefused;  // what addResidualCurvature reads
        calcPositionKinematics(model, lin.kin, lin.q, true, p.observedJoints_);
        const auto& K = lin.kin;
        double cost = 0;
        for (std::size_t i = 0; i < p.markerTasks_.size(); ++i) {
            if (!ws.markerPresent_[i]) continue;
            const MarkerTask& task = p.markerTasks_[i];
            const double s = ws.markerScale_[i];
            lin.markerPosition[i] = calcMarkerLocation(model, K, task.marker);
            lin.markerResidual[i] = s * (lin.markerPosition[i] - obs.col(static_cast<Eigen::Index>(i)));
            cost += lin.markerResidual[i].squaredNorm();
        }
        for (std::size_t i = 0; i < p.orientationTasks_.size(); ++i) {
            if (!ws.orientationPresent_[i]) continue;
            const OrientationTask& task = p.orientationTasks_[i];
            const Imu& imu = model.imus[static_cast<std::size_t>(task.imu)];
            const double s = std::sqrt(task.weight / orientationWeightTotal);
            const Eigen::Matrix3d R_model = K.X_GB[static_cast<std::size_t>(imu.body)].R * imu.X_BS.R;
            Eigen::Vector3d theta;
            Eigen::Matrix3d Jinv;
            calcRotationLog((*orientations)[i].transpose() * R_model, theta, Jinv);
            lin.orientationResidual[i] = s * theta;
            cost += lin.orientationResidual[i].squaredNorm();
            // A rotation rate w (ground) of the body turns the error by R_model^T w on the right.
            lin.orientationToError[i] = s * Jinv * R_model.transpose();
        }
        Eigen::Index row = 0;
        for (std::size_t j = 0; j < p.coordinateTasks_.size(); ++j, ++row) {
            const CoordinateTask& t = p.coordinateTasks_[j];
            const double s = std::sqrt(t.weight);
            lin.scalarResidual[row] = s * (lin.q[t.coordinate] - targets[static_cast<Eigen::Index>(j)]);
            const auto& entries = ws.scalarRows_[row];
            for (std::size_t e = 0; e < entries.size(); ++e) lin.scalarCoefficient[row][e] = s * coefficient(entries[e], lin);
            // q = g(x) through an exact coupler curves in x: d2(row)/dx2 = s g''.
            lin.scalarCurvature[row] = {entries.empty() ? -1 : entries[0].variable,
                                        entries.empty() || entries[0].coupler < 0 ? 0.0 : s * lin.couplerCurvature[entries[0].coupler]};
        }
        for (int k : p.penaltyCouplers_) {
            const auto& c = model.couplers[k];
            const FunctionValue fv = c.function.calc(lin.q[c.independent]);
            const double s = std::sqrt(p.settings_.constraintWeight);
            lin.scalarResidual[row] = s * (lin.q[c.dependent] - fv.f);
            // Entries: derivative of the dependent (first) and of the independent (after it).
            const auto& entries = ws.scalarRows_[row];
            lin.scalarCurvature[row] = {-1, 0.0};
            for (std::size_t e = 0; e < entries.size(); ++e) {
                const bool isDependent = static_cast<int>(e) < ws.dependentEntries_[row];
                lin.scalarCoefficient[row][e] = isDependent ? s * coefficient(entries[e], lin) : -s * fv.df * coefficient(entries[e], lin);
                // Penalty couplers leave both coordinates free (no exact coupler
                // exists then), so only f(q_ind) curves: d2(row)/dq_ind2 = -s f''.
                if (!isDependent) lin.scalarCurvature[row] = {entries[e].variable, -s * fv.ddf};
            }
            ++row;
        }
        cost += lin.scalarResidual.squaredNorm();
        return 0.5 * cost;
    }

    // Gauss-Newton Hessian J^T J and gradient J^T r, formed over the tree
    // (as the composite-rigid-body algorithm forms a mass matrix) instead of
    // marker by marker: marker i's Jacobian column for coordinate c is
    // s_i (w_c x p_i + v_c), with (w_c, v_c) c's twist about a point o and
    // p_i the marker's position from o, so
    //   (J^T J)(a, c) = sum over the markers moved by both of twist_a^T G_i twist_c,
    //   G_i = s_i^2 [ |p|^2 I - p p^T, [p]x ; [p]x^T, I ],
    // and (J^T r)(c) = twist_c . sum_i s_i (p_i x r_i, r_i). Summed per body
    // and then over each subtree, a pair costs one 6-vector dot product, and
    // no Jacobian is formed. A sensor adds A^T A to its body's rotational
    // block and A^T r to its torque (A: the map from a body rotation to its
    // error).
    // Each body's sums are about its own origin, and a child's are shifted to
    // its parent's origin as they are added: so the sums for coordinate c are
    // about a point near c's joint, and each term is as large as the lever
    // arms really are. About one point for all (the pelvis), a foot marker's
    // |p|^2 ~ 1 m^2 would cancel down to the ankle's 0.01 m^2 and cost two
    // digits, enough to move a direction the markers barely determine
    // (test_lab_trial's C3D-vs-TRC difference: 2.2e-4 deg so, 6.0e-5 per body).
    // withCurvature: the Hessian also takes the part of the residuals'
    // curvature that couples coordinates of different joints (withHessian
    // only; addResidualCurvature then adds the rest, making it Newton's).
    void formNormalEquations(const Linearization& lin, bool withHessian, bool withCurvature = false) {
        const Model& model = *p.model_;
        const auto& K = lin.kin;
        withCurvature = withCurvature && withHessian;
        for (auto& b : ws.bodySums_) {
            b.rotational.setZero();
            b.residualMoment.setZero();
            b.moment.setZero();
            b.torque.setZero();
            b.force.setZero();
            b.weight = 0;
        }
        for (std::size_t i = 0; i < p.markerTasks_.size(); ++i) {
            if (!ws.markerPresent_[i]) continue;
            const int body = model.markers[p.markerTasks_[i].marker].body;
            IkWorkspace::BodySums& b = ws.bodySums_[static_cast<std::size_t>(body)];
            const double s = ws.markerScale_[i], w = s * s;
            const Eigen::Vector3d r = lin.markerResidual[i], x = lin.markerPosition[i] - K.X_GB[static_cast<std::size_t>(body)].p;
            if (withHessian) {
                b.rotational.noalias() -= w * x * x.transpose();
                b.rotational.diagonal().array() += w * x.squaredNorm();
                b.moment += w * x;
                b.weight += w;
            }
            if (withCurvature) b.residualMoment.noalias() += (s * x) * r.transpose();
            b.torque += s * x.cross(r);
            b.force += s * r;
        }
        for (std::size_t i = 0; i < p.orientationTasks_.size(); ++i) {
            if (!ws.orientationPresent_[i]) continue;
            IkWorkspace::BodySums& b = ws.bodySums_[static_cast<std::size_t>(model.imus[static_cast<std::size_t>(p.orientationTasks_[i].imu)].body)];
            const Eigen::Matrix3d& A = lin.orientationToError[i];
            if (withHessian) b.rotational.noalias() += A.transpose() * A;
            b.torque.noalias() += A.transpose() * lin.orientationResidual[i];
        }
        for (auto it = p.observedJoints_.rbegin(); it != p.observedJoints_.rend(); ++it) {  // children before parents
            const Joint& joint = model.joints[static_cast<std::size_t>(*it)];
            if (joint.parentBody <= 0) continue;
            const IkWorkspace::BodySums& child = ws.bodySums_[static_cast<std::size_t>(joint.childBody)];
            IkWorkspace::BodySums& parent = ws.bodySums_[static_cast<std::size_t>(joint.parentBody)];
            // From the child's origin to the parent's: x' = x + d.
            const Eigen::Vector3d d = K.X_GB[static_cast<std::size_t>(joint.childBody)].p - K.X_GB[static_cast<std::size_t>(joint.parentBody)].p;
            if (withHessian) {
                // sum w x'x'^T = S + m_x d^T + d m_x^T + W d d^T, and rotational = tr(S) I - S.
                const Eigen::Matrix3d shift = child.moment * d.transpose() + d * child.moment.transpose() + child.weight * d * d.transpose();
                parent.rotational += child.rotational - shift;
                parent.rotational.diagonal().array() += shift.trace();
                parent.moment += child.moment + child.weight * d;
                parent.weight += child.weight;
            }
            if (withCurvature) parent.residualMoment.noalias() += child.residualMoment + d * child.force.transpose();
            parent.torque += child.torque + d.cross(child.force);
            parent.force += child.force;
        }
        // Coordinate c's twist about the origin of the body its joint moves
        // (a point x moves by axis x (x - origin) + linear), scaled by
        // d(coordinate)/d(its variable): the variable's own twist; projected
        // onto the subtree's wrench, its share of the gradient.
        ws.gradient_.setZero();
        for (int c = 0; c < model.getNumCoordinates(); ++c) {
            const IkProblem::ScalarRowEntry& source = p.coordinateSource_[c];
            if (source.variable < 0) continue;
            const double t = coefficient(source, lin);
            const int body = p.coordinateBody_[c];
            ws.twistAngular_.col(c) = t * K.axis.col(c);
            ws.twistLinear_.col(c) = t * (K.linear.col(c) + K.axis.col(c).cross(K.X_GB[static_cast<std::size_t>(body)].p - K.origin.col(c)));
            const IkWorkspace::BodySums& b = ws.bodySums_[static_cast<std::size_t>(body)];
            ws.gradient_[source.variable] += ws.twistAngular_.col(c).dot(b.torque) + ws.twistLinear_.col(c).dot(b.force);
        }
        if (withHessian) {
            ws.hessian_.setZero();
            int lastCoordinate = -1, variableC = -1, lastBodyA = -1;
            // G_subtree twist_c for the pairs' c: a wrench about the origin of
            // c's body (at), and the same wrench moved to the origin of a's
            // body, about which a's twist is taken. Pairs list c's ancestors
            // joint by joint, so it moves once per body, not once per pair.
            Eigen::Vector3d pushTorque = Eigen::Vector3d::Zero(), pushForce = Eigen::Vector3d::Zero(), at = Eigen::Vector3d::Zero();
            Eigen::Vector3d movedTorque = Eigen::Vector3d::Zero();
            // The curvature's share for a pair (a, c) where a's joint is an
            // ancestor of c's: moving a turns everything c moves, so
            // d2x/dq_a dq_c = w_a x (dx/dq_c) and, summed over c's subtree's
            // residuals, w_a . (M w_c - tr(M) w_c + v_c x F) with M = sum s x r^T
            // and F = sum s r about c's body's origin (curvedTorque).
            Eigen::Vector3d curvedTorque = Eigen::Vector3d::Zero();
            for (const auto& [a, c, inOneJoint] : p.coordinatePairs_) {
                if (c != lastCoordinate) {
                    lastCoordinate = c;
                    lastBodyA = -1;
                    const int body = p.coordinateBody_[c];
                    const IkWorkspace::BodySums& b = ws.bodySums_[static_cast<std::size_t>(body)];
                    const auto w = ws.twistAngular_.col(c), v = ws.twistLinear_.col(c);
                    pushTorque.noalias() = b.rotational * w;
                    pushTorque += b.moment.cross(v);
                    pushForce = b.weight * v - b.moment.cross(w);
                    variableC = p.coordinateSource_[c].variable;
                    at = K.X_GB[static_cast<std::size_t>(body)].p;
                    if (withCurvature) curvedTorque.noalias() = b.residualMoment * w - b.residualMoment.trace() * w + v.cross(b.force);
                }
                if (const int bodyA = p.coordinateBody_[a]; bodyA != lastBodyA) {
                    lastBodyA = bodyA;
                    movedTorque = pushTorque + (at - K.X_GB[static_cast<std::size_t>(bodyA)].p).cross(pushForce);
                }
                const int variableA = p.coordinateSource_[a].variable;
                double h = ws.twistAngular_.col(a).dot(movedTorque) + ws.twistLinear_.col(a).dot(pushForce);
                if (withCurvature && !inOneJoint) h += ws.twistAngular_.col(a).dot(curvedTorque);
                ws.hessian_(variableA, variableC) += h;
                if (a != c) ws.hessian_(variableC, variableA) += h;
            }
        }
        for (std::size_t row = 0; row < ws.scalarRows_.size(); ++row) {
            const auto& entries = ws.scalarRows_[row];
            for (std::size_t e = 0; e < entries.size(); ++e) {
                ws.gradient_[entries[e].variable] += lin.scalarCoefficient[row][e] * lin.scalarResidual[static_cast<Eigen::Index>(row)];
                if (withHessian)
                    for (std::size_t f = 0; f < entries.size(); ++f)
                        ws.hessian_(entries[e].variable, entries[f].variable) += lin.scalarCoefficient[row][e] * lin.scalarCoefficient[row][f];
            }
        }
    }

    // The rest of the residuals' curvature (formNormalEquations with
    // withCurvature first): within each joint, where its rotations compose
    // in order and its translations act in the parent's frame, so an earlier
    // rotation turns a later one (d2x/dtheta_k dtheta_i = u_k x (u_i x (x - o)),
    // o the joint's origin) and a translation turns nothing; each axis
    // function's own curvature f'' (a knee's splines); an exact coupler's g'';
    // and the scalar rows'.
    void addResidualCurvature(const Linearization& lin) {
        const Model& model = *p.model_;
        const auto& K = lin.kin;
        const auto slope = [&](int coordinate) { return coefficient(p.coordinateSource_[static_cast<std::size_t>(coordinate)], lin); };
        const auto variable = [&](int coordinate) { return p.coordinateSource_[static_cast<std::size_t>(coordinate)].variable; };
        // From the joint's child body's origin (where its subtree's sums are) to the joint's origin o.
        const auto offset = [&](int joint, int coordinate) -> Eigen::Vector3d {
            return K.X_GB[static_cast<std::size_t>(model.joints[static_cast<std::size_t>(joint)].childBody)].p - K.origin.col(coordinate);
        };
        const auto sumsOf = [&](int joint) -> const IkWorkspace::BodySums& {
            return ws.bodySums_[static_cast<std::size_t>(model.joints[static_cast<std::size_t>(joint)].childBody)];
        };
        const auto rateOf = [&](int joint, int axis) -> const KinematicsData::AxisRate& {
            return K.axisRate[static_cast<std::size_t>(K.axisStart[static_cast<std::size_t>(joint)] + axis)];
        };
        // sum s r . (u_k x (u_i x y)) = u_k^T M u_i - (u_k . u_i) tr M, with M about o (M + d F^T), once per joint.
        Eigen::Matrix3d momentAboutJoint = Eigen::Matrix3d::Zero();
        double trace = 0;
        int lastJoint = -1;
        for (const IkProblem::AxisPair& e : p.jointAxisPairs_) {
            if (e.joint != lastJoint) {
                lastJoint = e.joint;
                const IkWorkspace::BodySums& b = sumsOf(e.joint);
                const Eigen::Vector3d d = offset(e.joint, e.coordinateK);
                momentAboutJoint.noalias() = b.residualMoment + d * b.force.transpose();
                trace = momentAboutJoint.trace();
            }
            const auto& rk = rateOf(e.joint, e.axisK);
            const auto& ri = rateOf(e.joint, e.axisI);
            const double value = (rk.direction.dot(momentAboutJoint * ri.direction) - rk.direction.dot(ri.direction) * trace) * rk.df *
                                 ri.df * slope(e.coordinateK) * slope(e.coordinateI);
            ws.hessian_(variable(e.coordinateK), variable(e.coordinateI)) += value;
            if (e.axisK != e.axisI) ws.hessian_(variable(e.coordinateI), variable(e.coordinateK)) += value;
        }
        for (const IkProblem::MovingAxis& e : p.movingAxes_) {
            const auto& rate = rateOf(e.joint, e.axis);
            if (rate.ddf == 0) continue;
            const IkWorkspace::BodySums& b = sumsOf(e.joint);
            const bool rotation = model.joints[static_cast<std::size_t>(e.joint)].axes[static_cast<std::size_t>(e.axis)].isRotation;
            // sum s r . (unit axis's motion of x): u . (torque about o), or t . F.
            const double projected =
                rotation ? rate.direction.dot(b.torque + offset(e.joint, e.coordinate).cross(b.force)) : rate.direction.dot(b.force);
            const double t = slope(e.coordinate);
            ws.hessian_(variable(e.coordinate), variable(e.coordinate)) += rate.ddf * projected * t * t;
        }
        for (int c = 0; c < model.getNumCoordinates(); ++c) {
            const IkProblem::ScalarRowEntry& source = p.coordinateSource_[static_cast<std::size_t>(c)];
            if (source.variable < 0 || source.coupler < 0 || lin.couplerCurvature[static_cast<std::size_t>(source.coupler)] == 0) continue;
            const int joint = model.coordinates[static_cast<std::size_t>(c)].joint;
            const IkWorkspace::BodySums& b = sumsOf(joint);
            const double projected = K.axis.col(c).dot(b.torque + offset(joint, c).cross(b.force)) + K.linear.col(c).dot(b.force);
            ws.hessian_(source.variable, source.variable) += lin.couplerCurvature[static_cast<std::size_t>(source.coupler)] * projected;
        }
        for (std::size_t row = 0; row < ws.scalarRows_.size(); ++row)
            if (const auto [v, curvature] = lin.scalarCurvature[row]; v >= 0)
                ws.hessian_(v, v) += lin.scalarResidual[static_cast<Eigen::Index>(row)] * curvature;
    }

    // calcIkDerivatives: in the trial linearization, so the warm start stays.
    IkDerivatives calcDerivatives(const Eigen::VectorXd& x) {
        findPresentTasks();
        setTaskScales();
        newtonAllowed = true;
        IkDerivatives d;
        d.objective = linearize(x, ws.trial_);
        formNormalEquations(ws.trial_, true);
        d.gradient = ws.gradient_;
        d.gaussNewtonHessian = ws.hessian_;
        formNormalEquations(ws.trial_, true, true);
        addResidualCurvature(ws.trial_);
        d.newtonHessian = ws.hessian_;
        return d;
    }

    // The errors at the solution, from its linearization: marker i's residual
    // is s_i (p_i - x_i) and an orientation's is s theta, so no kinematics
    // pass is needed (it was one in seven of a frame's).
    void fillMarkerErrors(IkFrameResult& res) {
        const Linearization& at = ws.current_;
        double sumSq = 0, weighted = 0, maxErr = 0;
        int used = 0;
        for (std::size_t i = 0; i < p.markerTasks_.size(); ++i) {
            const auto idx = static_cast<Eigen::Index>(i);
            if (!ws.markerPresent_[i]) {
                res.markerError[idx] = std::numeric_limits<double>::quiet_NaN();
                continue;
            }
            const double e = at.markerResidual[i].norm() / ws.markerScale_[i];
            res.markerError[idx] = e;
            sumSq += e * e;
            weighted += p.markerTasks_[i].weight * e * e;
            maxErr = std::max(maxErr, e);
            ++used;
        }
        res.markersUsed = used;
        res.rmsError = used ? std::sqrt(sumSq / used) : std::numeric_limits<double>::quiet_NaN();
        res.maxError = used ? maxErr : std::numeric_limits<double>::quiet_NaN();
        res.totalSquaredError = sumSq;
        res.weightedSquaredError = weighted;
        for (std::size_t i = 0; i < p.orientationTasks_.size(); ++i)
            res.orientationError[static_cast<Eigen::Index>(i)] =
                ws.orientationPresent_[i] ? at.orientationResidual[i].norm() / std::sqrt(p.orientationTasks_[i].weight / orientationWeightTotal)
                                          : std::numeric_limits<double>::quiet_NaN();
    }

    void findPresentTasks() {
        for (std::size_t i = 0; i < p.markerTasks_.size(); ++i) {
            const auto col = obs.col(static_cast<Eigen::Index>(i));
            ws.markerPresent_[i] = col.allFinite() && col.cwiseAbs().maxCoeff() < kAbsurdMarkerCoordinate && p.markerTasks_[i].weight > 0;
        }
        for (std::size_t i = 0; i < p.orientationTasks_.size(); ++i)
            ws.orientationPresent_[i] = (*orientations)[i].allFinite() && p.orientationTasks_[i].weight > 0;
    }

    const IkFrameResult& run() {
        findPresentTasks();
        const IkSettings& set = p.settings_;
        // After Newton was refused, Gauss-Newton for a pause that doubles with
        // each refusal (to 64 frames): a subject whose markers leave a
        // direction undetermined does not pay a refused factor every frame.
        newtonAllowed = set.newtonHessian && p.orientationTasks_.empty() && ws.newtonPause_ == 0;
        if (ws.newtonPause_ > 0) --ws.newtonPause_;
        const bool hadWarmStart = ws.hasWarmStart_;
        // The same tasks now as in the two frames the line runs through (the
        // last of them solved from a warm start, so it is no cold guess).
        bool matchesLast = hadWarmStart;
        for (std::size_t i = 0; i < ws.lastPresent_.size(); ++i) matchesLast = matchesLast && ws.lastPresent_[i] == isTaskPresent(i);
        const bool sameTasks = matchesLast && ws.lastMatchedPrevious_;
        ws.lastMatchedPrevious_ = matchesLast;
        double ratio = 0;
        if (sameTasks && set.extrapolateStart && findExtrapolationRatio(ratio)) {
            ws.startQ_ = ws.current_.q + kExtrapolationDamping * ratio * (ws.current_.q - ws.previousQ_);  // sized alike: no allocation
        } else {
            ws.startQ_ = ws.current_.q;
        }
        ws.previousQ_ = ws.current_.q;
        if (ws.frameTime_ > ws.lastTime_) ws.shortestInterval_ = std::min(ws.shortestInterval_, ws.frameTime_ - ws.lastTime_);  // false for NaN
        ws.previousTime_ = ws.lastTime_;
        ws.lastTime_ = ws.frameTime_;
        ws.frameTime_ = std::numeric_limits<double>::quiet_NaN();
        ws.current_.q = ws.startQ_;
        solve();
        const bool rejecting = std::isfinite(set.outlierDistance) || set.outlierMedianFactor > 0;
        int outliers = 0;
        for (; outliers < set.maxOutliersPerFrame && rejecting; ++outliers) {
            int worst = -1;
            double worstError = outlierThreshold();
            for (std::size_t i = 0; i < p.markerTasks_.size(); ++i)
                if (ws.markerPresent_[i] && ws.result_.markerError[static_cast<Eigen::Index>(i)] > worstError)
                    worstError = ws.result_.markerError[static_cast<Eigen::Index>(i)], worst = static_cast<int>(i);
            if (worst < 0) break;
            ws.markerPresent_[static_cast<std::size_t>(worst)] = 0;
            ++ws.outlierCounts_[static_cast<std::size_t>(worst)];
            restart(ws.startQ_, hadWarmStart);
            solve();
        }
        // Diverged (or fits the remaining markers worse than an outlier would):
        // from the default pose, as a first frame.
        const auto diverged = [&] {
            const IkFrameResult& r = ws.result_;
            return !r.q.allFinite() || (rejecting && r.markersUsed > 0 && !(r.maxError <= outlierThreshold()));
        };
        bool reset = false;
        if (diverged()) {
            restart(ws.defaultQ_, false);
            solve();
            reset = true;
            if (!ws.result_.q.allFinite()) restart(ws.defaultQ_, false);  // never a warm start from garbage
        }
        if (newtonAllowed) {
            ws.newtonPauseLength_ = newtonRefused ? std::min(std::max(1, 2 * ws.newtonPauseLength_), 64) : 0;
            ws.newtonPause_ = ws.newtonPauseLength_;
        }
        ws.result_.outliers = outliers;
        ws.result_.reset = reset;
        // What this frame solved (outliers dropped), for the next frame's line; none through a frame that diverged.
        for (std::size_t i = 0; i < ws.lastPresent_.size(); ++i) ws.lastPresent_[i] = isTaskPresent(i);
        if (reset) ws.lastMatchedPrevious_ = false;
        return ws.result_;
    }

    // Marker task i, then orientation task i - (marker tasks), in this frame.
    char isTaskPresent(std::size_t i) const {
        const std::size_t nm = p.markerTasks_.size();
        return i < nm ? ws.markerPresent_[i] : ws.orientationPresent_[i - nm];
    }

    // How far along the line through the last two solutions this frame lies,
    // (t - t1) / (t1 - t0); 1 without times (frames taken as consecutive).
    // False unless both intervals are a frame's: each within 1.5 of the
    // shortest interval this workspace has seen.
    bool findExtrapolationRatio(double& ratio) const {
        const double t = ws.frameTime_, t1 = ws.lastTime_, t0 = ws.previousTime_;
        if (!(std::isfinite(t) && std::isfinite(t1) && std::isfinite(t0))) {
            ratio = 1;
            return !std::isfinite(t);  // no times at all: consecutive by assumption
        }
        if (!(t1 > t0 && t > t1)) return false;
        const double shortest = std::min({ws.shortestInterval_, t - t1, t1 - t0});
        if (t - t1 > 1.5 * shortest || t1 - t0 > 1.5 * shortest) return false;
        ratio = (t - t1) / (t1 - t0);
        return true;
    }

    // The residual above which a marker is an outlier in the current solution.
    double outlierThreshold() {
        const IkSettings& set = p.settings_;
        double threshold = set.outlierDistance;
        if (set.outlierMedianFactor > 0) {
            std::size_t n = 0;
            for (std::size_t i = 0; i < p.markerTasks_.size(); ++i)
                if (ws.markerPresent_[i]) ws.residuals_[n++] = ws.result_.markerError[static_cast<Eigen::Index>(i)];
            if (n > 0) {
                const auto mid = ws.residuals_.begin() + static_cast<std::ptrdiff_t>(n / 2);
                std::nth_element(ws.residuals_.begin(), mid, ws.residuals_.begin() + static_cast<std::ptrdiff_t>(n));
                threshold = std::min(threshold, std::max(set.outlierMedianFactor * *mid, kMinRelativeOutlier));
            }
        }
        return threshold;
    }

    void restart(const Eigen::VectorXd& q, bool warm) {
        ws.current_.q = q;
        ws.hasWarmStart_ = warm;
    }

    // The frame's task weights: each marker's share of those present, each sensor's of the sensors present.
    void setTaskScales() {
        double weightTotal = 0;
        for (std::size_t i = 0; i < p.markerTasks_.size(); ++i)
            if (ws.markerPresent_[i]) weightTotal += p.markerTasks_[i].weight * ws.markerWeightFactor_[i];
        if (weightTotal <= 0) weightTotal = 1;  // no marker this frame: only coordinate tasks act
        for (std::size_t i = 0; i < p.markerTasks_.size(); ++i)
            ws.markerScale_[i] = std::sqrt(p.markerTasks_[i].weight * ws.markerWeightFactor_[i] / weightTotal);
        orientationWeightTotal = 0;
        for (std::size_t i = 0; i < p.orientationTasks_.size(); ++i)
            if (ws.orientationPresent_[i]) orientationWeightTotal += p.orientationTasks_[i].weight;
        if (orientationWeightTotal <= 0) orientationWeightTotal = 1;
    }

    void solve() {
        const int nVar = p.getNumVariables();
        const IkSettings& set = p.settings_;
        setTaskScales();
        const bool firstFrame = !ws.hasWarmStart_;
        for (int v = 0; v < nVar; ++v) ws.x_[v] = std::clamp(ws.current_.q[p.variableCoordinate_[v]], lower(v), upper(v));
        double cost = linearize(ws.x_, ws.current_);
        double lambda = firstFrame ? 1e-3 : 1e-9;
        double nu = 2;
        const int maxIter = firstFrame ? set.maxIterationsFirstFrame : set.maxIterations;
        bool converged = nVar == 0;
        int iter = 0;
        // The factor of the last Hessian formed, and how far the solution has
        // moved since: see kReuseDistance.
        bool factorUsable = false, factorIsNewton = false;
        double movedSinceFactor = 0, lastStepMax = 0;
        while (!converged && iter < maxIter) {
            ++iter;
            // A frame's first step is Gauss-Newton's (from a warm start it gets as
            // close as Newton's would for the next to converge, and costs less).
            const bool newton = newtonAllowed && !newtonRefused && iter > 1;
            // Only a factor of the Hessian this step wants: Gauss-Newton's would slow Newton's steps to its rate.
            const bool reuse = factorUsable && factorIsNewton == newton && lambda <= kReuseLambda && movedSinceFactor < kReuseDistance;
            formNormalEquations(ws.current_, !reuse, newton);
            bool boundsChanged = false;
            for (int v = 0; v < nVar; ++v) {
                // A clamped coordinate sitting on its bound and pushed outward stays there this step.
                const char held = (ws.x_[v] <= lower(v) && ws.gradient_[v] > 0) || (ws.x_[v] >= upper(v) && ws.gradient_[v] < 0);
                boundsChanged = boundsChanged || held != ws.atBound_[v];
                ws.atBound_[v] = held;
                ws.step_[v] = held ? 0.0 : -ws.gradient_[v];
            }
            if (!reuse || boundsChanged) {
                if (reuse) formNormalEquations(ws.current_, true, newton);
                const auto factor = [&] {
                    for (int v = 0; v < nVar; ++v) ws.damping_[v] = lambda * std::max(ws.hessian_(v, v), 1e-12) + 1e-14;
                    return ws.cholesky_.factorize(ws.hessian_, ws.damping_, ws.atBound_);
                };
                bool factored = false;
                if (newton) {
                    addResidualCurvature(ws.current_);
                    factored = factor() && ws.cholesky_.getSmallestPivotRatio() >= kNewtonDetermined;
                    newtonRefused = !factored;
                    factorIsNewton = factored;
                    if (newtonRefused) formNormalEquations(ws.current_, true);  // back to Gauss-Newton's
                }
                if (!factored) factored = factor(), factorIsNewton = false;
                factorUsable = factored && ws.cholesky_.getSmallestPivotRatio() >= kReuseDetermined;
                movedSinceFactor = 0;
                if (!factored) {  // not positive definite to rounding: damp harder
                    lambda *= nu;
                    nu *= 2;
                    if (lambda > 1e16) break;
                    continue;
                }
            }
            ws.cholesky_.solveInPlace(ws.step_);
            for (int v = 0; v < nVar; ++v) ws.xTrial_[v] = std::clamp(ws.x_[v] + ws.step_[v], lower(v), upper(v));
            ws.step_ = ws.xTrial_ - ws.x_;
            const double stepMax = ws.step_.lpNorm<Eigen::Infinity>();
            const double trialCost = linearize(ws.xTrial_, ws.trial_);
            if (trialCost <= cost) {
                ws.hessianStep_.noalias() = ws.hessian_ * ws.step_;  // into the workspace: a product temporary would allocate
                const double predicted = -(ws.gradient_.dot(ws.step_) + 0.5 * ws.step_.dot(ws.hessianStep_));
                const double rho = predicted > 0 ? (cost - trialCost) / predicted : 1.0;
                ws.x_.swap(ws.xTrial_);
                std::swap(ws.current_, ws.trial_);
                cost = trialCost;
                lambda = std::max(lambda * std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3)), 1e-12);
                nu = 2;
                movedSinceFactor += stepMax;
                // An old factor must still contract the steps as Gauss-Newton's does
                // (it may not where the markers barely determine a direction); if not,
                // neither its step nor its convergence counts, and the next is fresh.
                const bool contracting = !reuse || stepMax <= kReuseContraction * lastStepMax;
                if (!contracting) factorUsable = false;
                if (stepMax < set.accuracy && contracting) converged = true;
                lastStepMax = stepMax;
            } else {
                // No decrease: at the optimum to rounding, or the step was too long.
                if (stepMax < 1e-3 * set.accuracy) converged = true;
                factorUsable = false;
                lambda *= nu;
                nu *= 2;
                if (lambda > 1e16) break;
            }
        }
        IkFrameResult& res = ws.result_;
        res.q = ws.current_.q;
        res.iterations = iter;
        res.converged = converged;
        res.objective = cost;
        fillMarkerErrors(res);
        ws.hasWarmStart_ = true;
    }
};

namespace {
// One frame's arguments against the problem (and the workspace made for it).
void checkFrameSizes(const char* function, const IkProblem& problem, const IkWorkspace& ws, const Eigen::Matrix3Xd& observations,
                     const Eigen::VectorXd& coordinateTargets, std::size_t orientations) {
    checkSize(function, "observations (columns, one per marker task)", observations.cols(), problem.getMarkerTasks().size());
    checkSize(function, "coordinateTargets", coordinateTargets.size(), problem.getCoordinateTasks().size());
    checkSize(function, "orientations (one per orientation task)", orientations, problem.getOrientationTasks().size());
    checkSize(function, "the workspace's variables", ws.getNumVariables(), problem.getNumVariables());
}
}  // namespace

const IkFrameResult& solveIkFrame(const IkProblem& problem, IkWorkspace& ws, const Eigen::Matrix3Xd& observations,
                                  const Eigen::VectorXd& coordinateTargets) {
    static const std::vector<Eigen::Matrix3d> kNone;
    checkFrameSizes("solveIkFrame", problem, ws, observations, coordinateTargets, kNone.size());
    IkAlgorithm algo{problem, ws, observations, coordinateTargets, &kNone};
    return algo.run();
}

const IkFrameResult& solveIkFrame(const IkProblem& problem, IkWorkspace& ws, const Eigen::Matrix3Xd& observations,
                                  const Eigen::VectorXd& coordinateTargets, const std::vector<Eigen::Matrix3d>& orientations) {
    checkFrameSizes("solveIkFrame", problem, ws, observations, coordinateTargets, orientations.size());
    IkAlgorithm algo{problem, ws, observations, coordinateTargets, &orientations};
    return algo.run();
}

IkDerivatives calcIkDerivatives(const IkProblem& problem, IkWorkspace& ws, const Eigen::Matrix3Xd& observations,
                                const Eigen::VectorXd& coordinateTargets, const Eigen::VectorXd& x) {
    if (!problem.getOrientationTasks().empty()) throw Error("calcIkDerivatives: orientation tasks have no Newton Hessian");
    checkFrameSizes("calcIkDerivatives", problem, ws, observations, coordinateTargets, 0);
    checkSize("calcIkDerivatives", "x", x.size(), problem.getNumVariables());
    static const std::vector<Eigen::Matrix3d> kNone;
    IkAlgorithm algo{problem, ws, observations, coordinateTargets, &kNone};
    return algo.calcDerivatives(x);
}

}  // namespace rtmsk
