#pragma once
// Marker inverse kinematics: equation (1) of the RTOSIM paper, with the
// normalisation OpenSim's IK tool uses, so its accuracy setting and its
// optimum are the same as OpenSim's:
//   min_q  1/2 sum_i w_i |x_i - p_i(q)|^2 / sum_i w_i        (markers present in the frame)
//        + 1/2 sum_j w_j (q_j - q_j_target)^2                (coordinate tasks)
//        + 1/2 w_c sum_k (q_dep_k - f_k(q_ind_k))^2          (couplers, only when w_c is finite)
//        + 1/2 sum_s w_s theta_s^2 / sum_s w_s               (orientation tasks, OpenSense's IMU IK)
// theta_s is the angle between the measured and the model's sensor frames;
// its Jacobian is exact (the inverse right Jacobian of SO(3) times the
// frame's angular-velocity Jacobian), so the optimum is OpenSim's too.
// With constraint weight infinity the couplers are exact: the dependent
// coordinate is eliminated, q_dep = f(q_ind), so they hold to rounding.
// Clamped coordinates are bounds, locked coordinates stay at their default.
//
// Solver: Levenberg-Marquardt on the normal equations, Gauss-Newton's for a
// frame's first step and Newton's after it (IkSettings::newtonHessian), formed
// over the skeleton's tree from per-body sums (no Jacobian is formed; see
// IkAlgorithm::formNormalEquations) and factored by a Cholesky that knows the
// tree's zeros (sparse_cholesky.hpp). Each frame warm-starts from the
// previous solution.
#include <array>
#include <Eigen/Core>
#include <limits>
#include <vector>

#include "algorithm/ik/sparse_cholesky.hpp"
#include "multibody/kinematics.hpp"
#include "multibody/model.hpp"

namespace rtmsk {

struct MarkerTask {
    int marker = -1;  // model marker index
    double weight = 1;
};

struct CoordinateTask {
    int coordinate = -1;
    double weight = 1;
};
// An IMU's orientation (OpenSense): the model's IMU frame should read the
// measured R_GS; its error is the angle of R_GS_measured^T R_GS_model.
struct OrientationTask {
    int imu = -1;  // model IMU index
    double weight = 1;
};

struct IkSettings {
    double accuracy = 1e-5;  // largest last step in any free coordinate (rad or m) to call a frame converged
    double constraintWeight = std::numeric_limits<double>::infinity();
    int maxIterations = 200;
    int maxIterationsFirstFrame = 2000;
    // Start each frame from the line through the last two solutions, at the
    // frame's time (IkWorkspace::setFrameTime; equal spacing without times):
    // a start one frame's acceleration away instead of one frame's speed,
    // which saves the solver an iteration or so at the same optimum. Only
    // through frames that solved the same tasks as this one (the same markers
    // and sensors, after outliers were dropped; from a warm start, not a
    // restart): a frame missing a sensor has another optimum, and a line
    // through it points elsewhere.
    // And only over consecutive frames (each interval within 1.5 of the
    // shortest seen): a worker handed frames far apart (four workers, say)
    // would extrapolate a line over several frames, which can start it in
    // another basin (seen: a pose 22 degrees off at the hip). The line's
    // slope is damped (kExtrapolationDamping): a direction the data barely
    // determines keeps whatever start it is given, so an undamped line would
    // carry its speed on frame after frame and drift (seen: the same trial
    // from a C3D and from its 9-digit TRC drifting 2.7e-4 deg apart in lumbar
    // rotation over 100 frames); damped, the speed dies out.
    bool extrapolateStart = true;
    // Newton's Hessian instead of Gauss-Newton's after a frame's first step:
    // J^T J plus the residuals' curvature, sum_k r_k d2r_k/dq2 (exact, over
    // the tree, as the normal equations are; IkAlgorithm::addResidualCurvature).
    // Gauss-Newton converges only linearly, at the rate that curvature sets
    // (each step about a tenth of the last on gait2392), Newton quadratically:
    // gait2392's 31 markers take 3.3 iterations a frame instead of 5.4, to the
    // same optimum. The first step stays Gauss-Newton's (from a warm start it
    // lands as close as Newton's would for the next to converge, and costs
    // less). Used only where Newton's Hessian is positive definite with every
    // direction determined (smallest pivot ratio at least kNewtonDetermined):
    // elsewhere, far from the optimum or with too few markers, the frame goes
    // on with Gauss-Newton, and so do the next frames for a while
    // (IkWorkspace::newtonPause_). Orientation tasks (IMU IK) always use
    // Gauss-Newton.
    bool newtonHessian = true;
    // Robustness, for live data. A marker whose residual after the solve
    // exceeds the outlier threshold is an outlier (a swapped, ghost or
    // jumping marker): the worst one is dropped and the frame solved again,
    // up to maxOutliersPerFrame times. The threshold is the smaller of
    // outlierDistance (m) and outlierMedianFactor times the frame's median
    // residual (never below kMinRelativeOutlier), so it follows how well the
    // model fits this subject. A frame still fitting worse than the
    // threshold, or not finite, is solved again from the default pose, so a
    // bad frame never becomes the next frame's warm start. The defaults (as
    // OpenSim) reject nothing; a non-finite solution is still restarted.
    double outlierDistance = std::numeric_limits<double>::infinity();
    double outlierMedianFactor = 0;  // 0: off
    int maxOutliersPerFrame = 3;
};

// The extrapolated start's slope factor (IkSettings::extrapolateStart): below 1,
// so speed in an undetermined direction decays as 0.8^n instead of drifting.
inline constexpr double kExtrapolationDamping = 0.8;

// A marker coordinate beyond this (m) is no measurement at all: the marker is
// treated as missing in the frame.
inline constexpr double kAbsurdMarkerCoordinate = 1e3;
// The smallest pivot ratio (SparseCholesky::getSmallestPivotRatio) a Newton
// Hessian's factor must have to steer: below it the curvature term decides a
// direction the markers barely determine, where it may point anywhere.
inline constexpr double kNewtonDetermined = 1e-3;
// A relative outlier threshold never goes below this (m): a near-perfect fit
// must not make ordinary soft-tissue motion an outlier.
inline constexpr double kMinRelativeOutlier = 0.1;

// Immutable description of one IK problem: shared by all workers.
class IkProblem {
public:
    IkProblem(const Model& model, std::vector<MarkerTask> markerTasks, std::vector<CoordinateTask> coordinateTasks,
              IkSettings settings, std::vector<OrientationTask> orientationTasks = {});

    const Model& getModel() const { return *model_; }
    const std::vector<MarkerTask>& getMarkerTasks() const { return markerTasks_; }
    const std::vector<CoordinateTask>& getCoordinateTasks() const { return coordinateTasks_; }
    const std::vector<OrientationTask>& getOrientationTasks() const { return orientationTasks_; }
    const IkSettings& getSettings() const { return settings_; }
    int getNumVariables() const { return static_cast<int>(variableCoordinate_.size()); }
    // The coordinate each solver variable is (the others are locked or follow a coupler).
    const std::vector<int>& getVariableCoordinates() const { return variableCoordinate_; }

private:
    friend class IkWorkspace;
    friend struct IkAlgorithm;
    // How a coordinate moves with the variables: the variable itself (coupler
    // -1) or an exactly coupled coordinate's independent one (its slope).
    struct ScalarRowEntry {
        int variable;
        int coupler;  // -1: d/dx = 1; else d/dx = slope of that exact coupler
    };
    const Model* model_;
    std::vector<MarkerTask> markerTasks_;
    std::vector<CoordinateTask> coordinateTasks_;
    IkSettings settings_;
    std::vector<int> variableCoordinate_;  // variable -> coordinate
    std::vector<int> coordinateVariable_;  // coordinate -> variable or -1
    std::vector<int> exactCouplers_;       // eliminated: q_dep set from q_ind
    std::vector<int> penaltyCouplers_;     // residual rows
    std::vector<OrientationTask> orientationTasks_;
    // The tree, for the normal equations (IkAlgorithm::formNormalEquations):
    // per coordinate, the variable that moves it (variable -1: none) and the
    // body its joint moves; each pair (a, b) of moving coordinates where a
    // also moves b's body (a's joint is b's or an ancestor), b's own pair last.
    std::vector<ScalarRowEntry> coordinateSource_;
    std::vector<int> coordinateBody_;
    // The joints, in model order, whose subtree holds a body some marker or
    // orientation task observes: the only poses the objective reads. A
    // subtree nothing observes (Rajagopal's patellae, toes and hands) adds
    // nothing to any sum, so its kinematics and its pairs below are skipped.
    std::vector<int> observedJoints_;
    struct CoordinatePair {
        int a, c;
        bool inOneJoint;  // a is an earlier coordinate of c's own joint (or c itself), not an ancestor joint's
    };
    std::vector<CoordinatePair> coordinatePairs_;
    // The residuals' curvature within a joint (IkAlgorithm::addResidualCurvature):
    // each pair of its rotation axes k <= i (in the joint's order) whose
    // coordinates move, and each moving axis's own function curvature.
    struct AxisPair {
        int joint, axisK, axisI, coordinateK, coordinateI;
    };
    struct MovingAxis {
        int joint, axis, coordinate;
    };
    std::vector<AxisPair> jointAxisPairs_;
    std::vector<MovingAxis> movingAxes_;
    // Where the normal equations may be non-zero (variable x variable), and
    // the order that factors them with the least fill: deepest body first.
    std::vector<std::vector<char>> hessianPattern_;
    std::vector<int> eliminationOrder_;

    std::vector<ScalarRowEntry> derivativeOf(int coordinate) const;
};

struct IkFrameResult {
    Eigen::VectorXd q;            // all coordinates, model units (rad, m)
    Eigen::VectorXd markerError;  // per marker task, m; NaN where the marker is missing
    double rmsError = 0;          // over the markers present, m
    double maxError = 0;
    double totalSquaredError = 0;     // sum e_i^2 over the markers used (OpenSim's total_squared_error)
    double weightedSquaredError = 0;  // sum w_i e_i^2 (not normalised)
    Eigen::VectorXd orientationError;  // per orientation task, rad; NaN where the sensor is missing
    double objective = 0;             // the minimised function above
    int markersUsed = 0;
    int iterations = 0;
    bool converged = false;
    int outliers = 0;    // markers rejected by their residual this frame
    bool reset = false;  // solved again from the default pose (diverged)
};

// Per-worker scratch: all memory the solver touches, sized once.
class IkWorkspace {
public:
    explicit IkWorkspace(const IkProblem& problem);
    const IkFrameResult& getResult() const { return result_; }
    int getNumVariables() const { return static_cast<int>(x_.size()); }  // the problem's it was made for
    // The time of the next frame solved (s), for the extrapolated start: a
    // worker that takes every other frame, or a trial with gaps, extrapolates
    // by the real intervals. Without it the frames count as equally spaced.
    void setFrameTime(double t) { frameTime_ = t; }
    // A solution another solver found (another IK worker's) at `time`: the
    // next frame starts from it instead of this workspace's own last
    // solution when it is the more recent of the two and not after the next
    // frame (setFrameTime first). A worker that takes every Nth frame, or
    // that was starved while the others went on, otherwise starts from a
    // pose N or more frames old, which can lie in another basin (seen: a
    // worker starting cold 40 frames in, 202 degrees off). No line is
    // extrapolated through it. Returns whether it was taken.
    bool offerWarmStart(const double* q, double time);
    // Marker task i's weight times `factor` (> 0) from the next frame on,
    // until set again: a marker gap filling placed rather than a camera saw
    // counts for less (1: as the task set says).
    void setMarkerWeightFactor(std::size_t task, double factor) { markerWeightFactor_.at(task) = factor > 0 ? factor : 1.0; }
    // Per marker task: frames in which it was rejected as an outlier.
    const std::vector<std::uint64_t>& getOutlierCounts() const { return outlierCounts_; }

private:
    friend struct IkAlgorithm;
    // Residuals at one point and what their Jacobian is made of: the bodies'
    // poses and the coordinates' screws (kin), the markers' positions, each
    // sensor's map from a body rotation to its error, and the scalar rows of
    // coordinate tasks and penalty couplers.
    struct Linearization {
        explicit Linearization(const Model& model) : kin(model) {}
        KinematicsData kin;
        std::vector<Eigen::Vector3d> markerPosition, markerResidual, orientationResidual;
        std::vector<Eigen::Matrix3d> orientationToError;
        Eigen::VectorXd scalarResidual;
        std::vector<std::array<double, 2>> scalarCoefficient;  // matches scalarRows_ entries
        std::vector<std::pair<int, double>> scalarCurvature;   // per scalar row: the variable and d2(row)/d(variable)2
        Eigen::VectorXd q;
        std::vector<double> couplerSlope, couplerCurvature;
    };
    // A body's share of the Gauss-Newton normal equations, summed over the
    // markers and sensors on it and then over its subtree: the 6 x 6
    // [rotational, [moment]x; [moment]x^T, weight I] and the wrench (torque, force)
    // that the coordinates' twists project onto the Hessian and the gradient.
    // For Newton's Hessian also sum s_i x_i r_i^T (x_i from the body's origin).
    struct BodySums {
        Eigen::Matrix3d rotational, residualMoment;
        Eigen::Vector3d moment, torque, force;
        double weight;
    };
    Linearization current_, trial_;
    std::vector<BodySums> bodySums_;
    Eigen::Matrix3Xd twistAngular_, twistLinear_;  // per coordinate, about the origin of the body its joint moves
    std::vector<std::vector<IkProblem::ScalarRowEntry>> scalarRows_;
    std::vector<int> dependentEntries_;  // per scalar row: leading entries that differentiate q_dep (penalty couplers)
    Eigen::VectorXd x_, xTrial_, gradient_, step_, hessianStep_;  // hessianStep_ = H step, kept to avoid a temporary
    // Gauss-Newton's J^T J, or Newton's: J^T J plus sum_k r_k d2r_k/dx2 (the one last factored).
    Eigen::MatrixXd hessian_;
    // Frames left on Gauss-Newton after Newton was refused, and the next such pause.
    int newtonPause_ = 0, newtonPauseLength_ = 0;
    Eigen::VectorXd damping_;  // Levenberg-Marquardt's, per variable
    SparseCholesky cholesky_;
    std::vector<char> atBound_, markerPresent_, orientationPresent_;
    IkFrameResult result_;
    bool hasWarmStart_ = false;
    Eigen::VectorXd startQ_;    // the frame's warm start, to solve again from after a rejection
    Eigen::VectorXd previousQ_;  // the solution before the last, at previousTime_
    std::vector<char> lastPresent_;    // the tasks (markers, then sensors) the last frame solved
    bool lastMatchedPrevious_ = false;  // and they were the frame before's, from a warm start
    double frameTime_ = std::numeric_limits<double>::quiet_NaN(), lastTime_ = frameTime_, previousTime_ = frameTime_;
    double shortestInterval_ = std::numeric_limits<double>::infinity();
    Eigen::VectorXd defaultQ_;  // the safe pose a diverged frame restarts from
    std::vector<double> residuals_;  // scratch for the median residual
    std::vector<double> markerScale_;  // sqrt(w_i / sum w) over the frame's markers: residual i is s_i (p_i - x_i)
    std::vector<double> markerWeightFactor_;  // per marker task, this frame's factor on its weight (setMarkerWeightFactor)
    std::vector<std::uint64_t> outlierCounts_;
};

// Solves one frame. observations: 3 x (number of marker tasks), in metres, NaN
// columns for missing markers. coordinateTargets: one per coordinate task
// (may be empty when there are none). Allocates nothing.
const IkFrameResult& solveIkFrame(const IkProblem& problem, IkWorkspace& ws, const Eigen::Matrix3Xd& observations,
                                  const Eigen::VectorXd& coordinateTargets);
// With orientation tasks: `orientations` holds the measured R_GS of each
// (a NaN matrix for a sensor missing this frame). Allocates nothing.
const IkFrameResult& solveIkFrame(const IkProblem& problem, IkWorkspace& ws, const Eigen::Matrix3Xd& observations,
                                  const Eigen::VectorXd& coordinateTargets, const std::vector<Eigen::Matrix3d>& orientations);

// The objective's gradient and Hessians at the solver variables x (one per
// getVariableCoordinates() entry), as the solver forms them: Gauss-Newton's
// J^T J and Newton's, J^T J plus the residuals' curvature. For tests and
// diagnostics (marker and coordinate tasks; not orientation tasks).
struct IkDerivatives {
    double objective = 0;
    Eigen::VectorXd gradient;
    Eigen::MatrixXd gaussNewtonHessian, newtonHessian;
};
IkDerivatives calcIkDerivatives(const IkProblem& problem, IkWorkspace& ws, const Eigen::Matrix3Xd& observations,
                                const Eigen::VectorXd& coordinateTargets, const Eigen::VectorXd& x);

}  // namespace rtmsk
