#pragma once
// Offline joint reactions, run from OpenSim's AnalyzeTool setup as its
// JointReaction analysis runs (algorithm/joint_reaction.hpp for the
// mechanics): the AnalyzeTool's frames and states (tools/analyze_states.hpp),
// every actuator's force from the forces file by name (static
// optimisation's _force.sto), the setup's external loads, forward-dynamics
// accelerations, and OpenSim's output, <tool>_<analysis>_ReactionLoads.sto.
//
// The forces file must name every muscle and actuator of the model and the
// setup's force sets: a missing one is named, column by column; a column
// that is no actuator (the external loads OpenSim records beside them) is
// ignored, said, and never applied to anything; its rows are interpolated
// linearly at the analysis' frames, which must lie within its time range.
// Without a forces file OpenSim builds the forces from the muscles' states
// (activations, fibre lengths), which rtmsk does not simulate: a model with
// muscles or actuators is then refused; one without (a pendulum) runs, as
// OpenSim's warning says, on its passive forces and gravity alone.
#include <string>
#include <vector>

#include "algorithm/joint_reaction.hpp"
#include "io/table_io.hpp"
#include "parsers/setup/analyze_setup.hpp"
#include "tools/tool_support.hpp"

namespace rtmsk {

struct JointReactionRun {
    std::vector<std::string> labels;  // OpenSim's, 9 per reaction
    Eigen::VectorXd time;
    Eigen::MatrixXd loads;            // frames x labels
    Eigen::MatrixXd accelerations;    // frames x coordinates: forward dynamics' q''
    std::vector<std::string> contactLabels;  // <knee>_medial, <knee>_lateral per knee asked for (none: not asked)
    Eigen::MatrixXd contacts;                // frames x contactLabels, N, compressive positive
};

struct JointReactionToolOptions {
    ProgressCallback progress;
    // Knee contact (trial/joint_reactions.hpp): these joints' reactions on
    // their tibias split medial and lateral, the condyles this far apart (m).
    std::vector<std::string> kneeContact;
    double intercondylarDistance = 0.04;
};

// rtmsk analyze --setup: an AnalyzeTool setup's JointReaction (tools/tool_support.hpp's contract).
struct JointReactionToolRun {
    Model model;
    JointReactionRun result;
    std::vector<std::string> warnings;  // the loader's and the tool's
    std::vector<std::string> notes;     // what the forces file held, as OpenSim says it
    std::vector<std::string> inputs;
};
JointReactionToolRun runJointReactionTool(const JointReactionSetup& setup, const JointReactionToolOptions& options = {});
// OpenSim's "Joint Reaction Loads" table.
Table makeJointReactionTable(const JointReactionRun& run);
// The medial and lateral knee contact forces ("Knee Contact Forces").
Table makeKneeContactTable(const JointReactionRun& run);
// <tool>_<analysis>_ReactionLoads.sto in the results directory, and with
// knee contact asked for, <tool>_<analysis>_KneeContact.sto.
std::vector<std::string> writeJointReactionOutputs(const JointReactionToolRun& run, const JointReactionSetup& setup);

}  // namespace rtmsk
