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
#include "trial/external_loads.hpp"
#include "tools/c3d_input.hpp"
#include "tools/tool_support.hpp"
#include "trial/ik_tasks.hpp"
#include "trial/joint_loads.hpp"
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

// <out stem>_joint_loads.sto: the joint-load layout (trial/joint_loads.hpp), scaled.
Table makeJointLoadsTable(const Model& model, const IdResult& r, const JointLoadScale& scale);

// rtmsk id: OpenSim's InverseDynamicsTool, from its setup (tools/tool_support.hpp's contract).
struct IdToolOptions {
    std::optional<C3dInputOptions> c3d;  // the plates of a C3D instead of the setup's external loads
    std::string normalize = "none";      // the joint loads' normalisation (makeJointLoadScale)
    double heightM = 0;
};
struct IdToolRun {
    Model model;
    IdResult result;
    JointLoadScale jointLoadScale;
    std::string loadsDescription;       // "2 plate(s) of walk.c3d", "2 from grf.mot", "" (none)
    std::vector<std::string> notes;     // which foot each C3D plate went to
    std::vector<std::string> warnings;  // the loader's and the tool's
    std::vector<std::string> inputs;    // the files read
    int guessedFrames = 0;              // solved frames whose IK pose rtmsk ik marked guessed (rtmsk_ik_valid = 0)
};
IdToolRun runIdTool(const IdSetup& setup, const IdToolOptions& options = {});
// The setup's output (OpenSim's columns) and <out stem>_joint_loads.sto beside it.
std::vector<std::string> writeIdOutputs(const IdToolRun& run, const IdSetup& setup);

}  // namespace rtmsk
