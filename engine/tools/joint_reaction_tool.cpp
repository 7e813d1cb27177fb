#include "tools/joint_reaction_tool.hpp"

#include <algorithm>
#include <filesystem>
#include <memory>

#include "common/error.hpp"
#include "common/text.hpp"
#include "parsers/setup/external_loads_setup.hpp"
#include "tools/analyze_states.hpp"
#include "trial/external_loads.hpp"
#include "trial/joint_reactions.hpp"
#include "trial/so_problem.hpp"

namespace rtmsk {

namespace fs = std::filesystem;

namespace {

// The forces file's column of every muscle and actuator (by name), refused
// naming every one it lacks; its other columns are said and ignored.
struct ForceColumns {
    std::vector<int> muscle, actuator;
};
ForceColumns findForceColumns(const Model& model, const std::vector<Actuator>& actuators, const Table& forces, std::vector<std::string>& notes) {
    ForceColumns c;
    std::vector<std::string> missing;
    std::vector<char> used(forces.labels.size(), 0);
    const auto find = [&](const std::string& name) {
        const int col = forces.findColumn(name);
        if (col < 0) missing.push_back(name);
        else used[static_cast<std::size_t>(col)] = 1;
        return col;
    };
    for (const Muscle& m : model.muscles) c.muscle.push_back(find(m.name));
    for (const Actuator& a : actuators) c.actuator.push_back(find(a.name));
    if (!missing.empty()) {
        std::string names;
        for (std::size_t k = 0; k < missing.size(); ++k) names += (k ? ", " : "") + missing[k];
        throw Error(forces.file + ": the forces file has no column for " + std::to_string(missing.size()) + " of the " +
                    std::to_string(c.muscle.size() + c.actuator.size()) + " actuators the joint reactions apply: " + names +
                    " (a forces file from static optimisation of this model and force set names every one)");
    }
    std::vector<std::string> extra;
    for (std::size_t k = 0; k < used.size(); ++k)
        if (!used[k]) extra.push_back(forces.labels[k]);
    notes.push_back("forces from " + forces.file + ": " + std::to_string(c.muscle.size()) + " muscles and " + std::to_string(c.actuator.size()) +
                    " actuators by name, " + text::formatShortest(forces.time[0]) + " to " + text::formatShortest(forces.time[forces.time.size() - 1]) + " s");
    if (!extra.empty()) {
        std::string names;
        for (std::size_t k = 0; k < extra.size() && k < 6; ++k) names += (k ? ", " : "") + extra[k];
        if (extra.size() > 6) names += ", ...";
        notes.push_back("  " + std::to_string(extra.size()) + " of its columns are no actuator of the model and are ignored (" + names +
                        "; OpenSim records the external loads there)");
    }
    return c;
}

// Row r of the forces file interpolated at t (within its range: checked before).
double interpolate(const Table& forces, int column, double t) {
    const Eigen::VectorXd& time = forces.time;
    const auto it = std::upper_bound(time.data(), time.data() + time.size(), t);
    const Eigen::Index hi = std::min<Eigen::Index>(std::max<Eigen::Index>(it - time.data(), 1), time.size() - 1), lo = hi - 1;
    if (time.size() == 1) return forces.data(0, column);
    const double w = (t - time[lo]) / (time[hi] - time[lo]);
    return (1 - w) * forces.data(lo, column) + w * forces.data(hi, column);
}

}  // namespace

JointReactionToolRun runJointReactionTool(const JointReactionSetup& setup, const JointReactionToolOptions& options) {
    JointReactionToolRun run;
    run.model = loadToolModel(setup.setupFile, setup.modelFile, "", &run.warnings);
    const Model& model = run.model;
    run.inputs = {setup.setupFile, model.sourceFile, setup.coordinatesFile, setup.statesFile, setup.externalLoadsFile, setup.forcesFile};
    run.inputs.insert(run.inputs.end(), setup.forceSetFiles.begin(), setup.forceSetFiles.end());
    if (setup.replaceForceSet)
        throw Error(setup.setupFile + ": replace_force_set true would drop the model's muscles; only the model's force set plus the force set files "
                                      "is supported");
    std::vector<Actuator> actuators = collectActuators(model, setup.forceSetFiles, &run.warnings);
    const std::vector<JointReactionSpec> specs = bindJointReactions(model, setup.jointNames, setup.onBodies, setup.inFrames, &run.warnings);
    if (specs.empty()) throw Error(setup.setupFile + ": none of joint_names is a joint of " + model.name);
    const AnalyzeStates states = prepareAnalyzeStates(model, setup, &run.warnings);
    const std::vector<KneeContactSpec> knees = bindKneeContacts(model, options.kneeContact, options.intercondylarDistance);

    Table forces;
    ForceColumns columns;
    if (!setup.forcesFile.empty()) {
        if (!fs::exists(setup.forcesFile))
            throw Error(setup.setupFile + ": its <forces_file> is " + setup.forcesFile + ", which does not exist; give the forces with --forces "
                                          "<force.sto> (rtmsk so writes one)");
        forces = readTable(setup.forcesFile);
        forces.requireIncreasingTime();
        columns = findForceColumns(model, actuators, forces, run.notes);
        const double first = states.time[0], last = states.time[states.time.size() - 1];
        if (first < forces.time[0] - 1e-9 || last > forces.time[forces.time.size() - 1] + 1e-9)
            throw Error(setup.forcesFile + ": the forces cover " + text::formatShortest(forces.time[0]) + " to " +
                        text::formatShortest(forces.time[forces.time.size() - 1]) + " s, but the joint reactions' frames run from " +
                        text::formatShortest(first) + " to " + text::formatShortest(last) + " s (" + setup.setupFile +
                        ": start_time, end_time); give times within the forces' range");
    } else if (!model.muscles.empty() || !actuators.empty()) {
        throw Error(setup.setupFile + ": no <forces_file>: OpenSim would build the forces of " + std::to_string(model.muscles.size()) + " muscles and " +
                    std::to_string(actuators.size()) + " actuators from their states (activations, fibre lengths), which rtmsk does not simulate; "
                    "give the forces_file static optimisation writes (rtmsk so --setup ...)");
    } else {
        run.notes.push_back("no forces_file: actuator forces constructed from the states (as OpenSim says; this model has no actuators, so only "
                            "gravity, its passive forces and the external loads act)");
    }
    std::unique_ptr<ExternalLoads> loads;
    if (!setup.externalLoadsFile.empty()) {
        const ExternalLoadsSpec spec = readExternalLoads(setup.externalLoadsFile);
        loads = std::make_unique<ExternalLoads>(&model, spec, readTable(spec.dataFile));
    }

    const JointReactionProblem problem(model, std::move(actuators), specs);
    JointReactionData data(problem);
    JointReactionRun& result = run.result;
    result.labels = problem.getColumnLabels();
    result.time = states.time;
    const Eigen::Index frames = states.time.size();
    result.loads.resize(frames, static_cast<Eigen::Index>(result.labels.size()));
    result.accelerations.resize(frames, model.getNumCoordinates());
    for (const KneeContactSpec& k : knees) result.contactLabels.push_back(k.name + "_medial"), result.contactLabels.push_back(k.name + "_lateral");
    result.contacts.resize(frames, static_cast<Eigen::Index>(result.contactLabels.size()));
    Eigen::VectorXd q, qd, muscleForces = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(model.muscles.size())),
                       actuatorForces = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(problem.getActuators().size()));
    std::vector<AppliedLoad> applied;
    for (Eigen::Index r = 0; r < frames; ++r) {
        const double t = states.time[r];
        q = states.q.row(r).transpose();
        qd = states.qd.row(r).transpose();
        for (std::size_t m = 0; m < columns.muscle.size(); ++m) muscleForces[static_cast<Eigen::Index>(m)] = interpolate(forces, columns.muscle[m], t);
        for (std::size_t a = 0; a < columns.actuator.size(); ++a)
            actuatorForces[static_cast<Eigen::Index>(a)] = interpolate(forces, columns.actuator[a], t);
        applied.clear();
        if (loads) loads->calcLoads(t, applied);
        const std::vector<ReactionLoad>& reactions = calcJointReactions(problem, data, q, qd, muscleForces, actuatorForces, applied);
        for (std::size_t k = 0; k < reactions.size(); ++k) {
            const auto c = static_cast<Eigen::Index>(9 * k);
            result.loads.block<1, 3>(r, c) = reactions[k].force.transpose();
            result.loads.block<1, 3>(r, c + 3) = reactions[k].moment.transpose();
            result.loads.block<1, 3>(r, c + 6) = reactions[k].point.transpose();
        }
        result.accelerations.row(r) = data.getAccelerations().transpose();
        for (std::size_t k = 0; k < knees.size(); ++k) {
            const KneeContact c = calcKneeContact(knees[k], data.getJointLoads()[static_cast<std::size_t>(knees[k].joint)],
                                                  data.getPoses()[static_cast<std::size_t>(knees[k].tibia)]);
            result.contacts(r, static_cast<Eigen::Index>(2 * k)) = c.medial;
            result.contacts(r, static_cast<Eigen::Index>(2 * k + 1)) = c.lateral;
        }
        if (options.progress) options.progress(static_cast<int>(r + 1), static_cast<int>(frames));
    }
    return run;
}

Table makeJointReactionTable(const JointReactionRun& run) {
    return makeTable("Joint Reaction Loads", run.labels, run.time, run.loads);  // as OpenSim titles it
}

Table makeKneeContactTable(const JointReactionRun& run) { return makeTable("Knee Contact Forces", run.contactLabels, run.time, run.contacts); }

std::vector<std::string> writeJointReactionOutputs(const JointReactionToolRun& run, const JointReactionSetup& setup) {
    const fs::path stem = fs::path(setup.resultsDirectory) / (setup.toolName + "_" + setup.analysisName);
    std::vector<std::string> outputs = {stem.string() + "_ReactionLoads.sto"};
    if (!run.result.contactLabels.empty()) outputs.push_back(stem.string() + "_KneeContact.sto");
    refuseOutputsOverInputs(outputs, run.inputs);
    writeToolTable(outputs[0], makeJointReactionTable(run.result));
    if (outputs.size() > 1) writeToolTable(outputs[1], makeKneeContactTable(run.result));
    return outputs;
}

}  // namespace rtmsk
