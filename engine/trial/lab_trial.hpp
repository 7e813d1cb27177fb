#pragma once
// A lab trial as the offline tools use it: a C3D's markers and plates in the
// model's axes and units, the plates as an OpenSim ground-reaction table and
// ExternalLoads, and which foot each plate's load acts on.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "io/c3d_io.hpp"
#include "io/table_io.hpp"
#include "io/trc_io.hpp"
#include "multibody/model.hpp"
#include "parsers/setup/external_loads_setup.hpp"

namespace rtmsk {

// "x,z,-y" (row k: the signed lab axis that is the model's axis k) -> the
// rotation; "" is the identity. Throws Error naming `what` when it is not a rotation.
Eigen::Matrix3d parseLabAxes(const std::string& axes, const std::string& what);

// The C3D's markers in metres and model axes, frame times from zero.
MarkerTrajectories makeMarkerTrajectories(const C3dTrial& trial, const Eigen::Matrix3d& labToModel);

// Every analog sample of every plate as OpenSim's ground-reaction table,
// the ground's load on the subject in model axes: per plate n (from 1)
// "n_ground_force_v{x,y,z}" (N), "n_ground_force_p{x,y,z}" (m) and
// "n_ground_torque_{x,y,z}" (N m). The point is the centre of pressure while
// the plate carries more than minLoadN along its normal (its torque then the
// free moment), else the plate's centre; the wrench is exact either way.
Table makeGroundReactionTable(const C3dTrial& trial, const Eigen::Matrix3d& labToModel, double minLoadN);
// "n_ground_" for plate index p (0-based): the prefix of its columns.
std::string getPlateColumnPrefix(int plate);

// One ground load over time (a plate, or an ExternalForce of a GRF file):
// force (N) and point (m) in the model's ground frame, samples x 3.
struct GroundLoadTrack {
    std::string name;
    Eigen::VectorXd time;
    Eigen::MatrixXd force, point;
};
// The tracks of an ExternalLoads spec's forces whose force and point are
// expressed in ground (columns <identifier>x/y/z of `data`).
std::vector<GroundLoadTrack> findGroundLoadTracks(const ExternalLoadsSpec& spec, const Table& data);

// The feet of a model: each body whose name starts with "calcn", with the
// bodies it carries (the toes), in model order.
struct Foot {
    int body = -1;
    std::vector<int> bodies;  // the foot's own body first
};
std::vector<Foot> findFeet(const Model& model);

// Which foot a load acts on: the foot (findFeet, with the markers on its bodies)
// whose markers come nearest, in the horizontal plane (normal to gravity),
// the load's point while it carries more than minLoadN. `body` is empty when
// the load never does (it can be left out).
struct FootAssignment {
    std::string body;
    int contactFrames = 0;     // marker frames with the load on
    double meanDistance = 0;   // m, the chosen foot's
    double runnerUpDistance = 0;  // m, the next foot's (small margin: ambiguous)
};
std::vector<FootAssignment> assignLoadsToFeet(const Model& model, const MarkerTrajectories& markers,
                                              const std::vector<GroundLoadTrack>& loads, double minLoadN = 50);

// ExternalLoads for the plates of makeGroundReactionTable: plate p acts on
// bodies[p] (an empty name leaves the plate out), data from `dataFile`.
ExternalLoadsSpec makePlateExternalLoads(const std::vector<std::string>& bodies, const std::string& dataFile);

}  // namespace rtmsk
