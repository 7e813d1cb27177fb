#pragma once
// A C3D as the batch tools take it (`rtmsk convert`, `ik`, `id`, `analyze
// delay`): its markers in the model's axes and metres, its plates as
// OpenSim's ground-reaction table, and which body each plate's load acts on.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "io/c3d_io.hpp"
#include "io/table_io.hpp"
#include "io/trc_io.hpp"
#include "multibody/model.hpp"
#include "trial/lab_trial.hpp"

namespace rtmsk {

struct C3dInputOptions {
    std::string file;
    std::string axes;                 // "x,z,-y": the lab's axis that is each of the model's ("": as recorded)
    double minLoadN = 0;              // below it a plate's point is its centre
    std::vector<std::string> bodies;  // per plate ("": left out); empty: the nearest foot, with a model
};

struct C3dInput {
    C3dTrial trial;
    Eigen::Matrix3d labToModel;
    MarkerTrajectories markers;            // metres, model axes
    Table grf;                             // makeGroundReactionTable
    std::vector<std::string> plateBodies;  // per plate; "" = left out; empty = unknown (no model, no bodies)
    std::vector<FootAssignment> feet;      // per plate, when chosen by the markers (for the report)
};

// Refuses bodies that do not match the plates (or the model) by name.
C3dInput readC3dInput(const C3dInputOptions& options, const Model* model);
// "plate 1 -> calcn_r (foot markers 52 mm from its centre of pressure ...)" per plate chosen by the markers.
std::vector<std::string> describeFootAssignments(const C3dInput& input);
// The ExternalLoads of its plates (none without plates or bodies).
ExternalLoadsSpec makeC3dExternalLoads(const C3dInput& input);

// rtmsk convert: a C3D as OpenSim's files (tools/tool_support.hpp's contract).
struct ConvertToolRun {
    C3dInput input;
    std::vector<std::string> notes;  // which foot each plate went to
    std::vector<std::string> inputs;
};
// modelFile: "" or a model whose feet the plates are assigned to.
ConvertToolRun runConvertTool(const C3dInputOptions& options, const std::string& modelFile);
// <dir>/<trial>.trc, and with plates <trial>_grf.mot, and with their bodies
// <trial>_external_loads.xml; dir "" is the C3D's folder.
std::vector<std::string> writeConvertOutputs(const ConvertToolRun& run, const std::string& dir);

}  // namespace rtmsk
