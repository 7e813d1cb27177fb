#pragma once
// Offline inverse dynamics that reproduces OpenSim's InverseDynamicsTool:
//  1. with a cut-off >= 0: pad the coordinates by half their length at each end
//     (odd reflection, time too), resample at the smallest time step with a
//     quintic natural spline if the steps are not uniform, and filter with the
//     3rd-order zero-phase Butterworth;
//  2. degrees to radians (rotational coordinates);
//  3. quintic natural splines give q, q' and q'' (also with cut-off -1);
//  4. solve at the (padded, resampled) sample times inside the time range.
#include <optional>
#include <string>
#include <vector>

#include "algorithm/inverse_dynamics.hpp"
#include "parsers/setup/id_setup.hpp"
#include "tools/external_loads.hpp"
#include "multibody/model.hpp"
#include "signal/natural_spline.hpp"
#include "io/table_io.hpp"

namespace rtmsk {


// Coordinate trajectories prepared exactly as OpenSim's ID tool prepares them.
struct CoordinateTrajectories {
    Eigen::VectorXd time;          // padded / resampled sample times
    std::vector<int> splineColumn; // per model coordinate: spline column, or -1 (default value)
    std::unique_ptr<NaturalSpline> spline;
    // q, q', q'' of every model coordinate at t (model units).
    void calc(const Model& model, double t, Eigen::VectorXd& q, Eigen::VectorXd& qd, Eigen::VectorXd& qdd) const;
};

CoordinateTrajectories prepareCoordinates(const Model& model, const Table& coordinates, double cutoffHz,
                                          const std::string& fileForMessages, std::vector<std::string>* warnings = nullptr);

struct IdResult {
    std::vector<std::string> labels;
    Eigen::VectorXd time;
    Eigen::MatrixXd tau;  // frames x coordinates, model order
    Eigen::MatrixXd jointLoads;  // frames x kJointLoadValues per joint (packJointLoads, unscaled)
    double solveSeconds = 0;
};

// The model's passive forces (CoordinateLimitForce) act, as in OpenSim's ID
// tool, unless `forcesToExclude` names them or says All (case-insensitive
// keyword); muscles never do (their states are unknown here).
IdResult runInverseDynamicsTool(const Model& model, const Table& coordinates, const ExternalLoads* loads, double cutoffHz,
                                const std::optional<std::pair<double, double>>& timeRange, const std::string& coordinatesFile,
                                std::vector<std::string>* warnings = nullptr, const std::vector<std::string>& forcesToExclude = {});

// OpenSim's ID output: its columns in OpenSim's order (getOpenSimCoordinateOrder).
Table makeGeneralizedForcesTable(const Model& model, const IdResult& r);
// The order OpenSim's multibody system numbers the coordinates, which its ID
// tool writes: joints by their depth below ground (ground's children first),
// in file order within a depth, each joint's coordinates as listed.
std::vector<int> getOpenSimCoordinateOrder(const Model& model);

// Joint loads labelled as OpenSim's JointReaction labels them: for each joint,
// what the parent applies to the child through it, about the joint centre,
// in the child's frame, then the parent's, then the centre in ground:
//   <joint>_on_<child>_in_<child>_{fx,fy,fz,mx,my,mz}
//   <joint>_on_<child>_in_<parent>_{fx,fy,fz,mx,my,mz}
//   <joint>_on_<child>_in_ground_{px,py,pz}
// The knee adduction moment is knee_<side>_on_tibia_<side>_in_tibia_<side>_mx
// in the gait models (the tibia's x points forwards).
inline constexpr int kJointLoadValues = 15;  // as the pipeline's Field::JointLoads
std::vector<std::string> getJointLoadLabels(const Model& model);
// [rt] One frame's values in that layout (kJointLoadValues per joint), into out.
void packJointLoads(const std::vector<JointLoad>& loads, double* out);
// Normalisation: "none", "mass" (forces and moments per kg of body mass) or
// "mass-height" (forces per kg, moments per kg and metre of height).
struct JointLoadScale {
    double force = 1, moment = 1;
    std::string description = "N, N m";
};
JointLoadScale makeJointLoadScale(const Model& model, const std::string& normalize, double heightM);
// Per column of the joint-load layout: the factor for that value (the centre is not scaled).
std::vector<double> getJointLoadColumnScales(const JointLoadScale& scale, std::size_t joints);
Table makeJointLoadsTable(const Model& model, const IdResult& r, const JointLoadScale& scale);

}  // namespace rtmsk
