#include "tools/so_tool.hpp"

#include <algorithm>
#include <chrono>
#include <filesystem>

#include "common/error.hpp"
#include "multibody/passive_force.hpp"
#include "signal/natural_spline.hpp"
#include "parsers/setup/external_loads_setup.hpp"
#include "trial/external_loads.hpp"
#include "tools/analyze_states.hpp"
#include "tools/id_tool.hpp"

namespace rtmsk {

namespace fs = std::filesystem;

int StaticOptimizationRun::countUnconverged() const {
    int n = 0;
    for (const auto& s : status) n += s.converged ? 0 : 1;
    return n;
}

namespace {
// OpenSim's force file lists the model's ForceSet in its order (muscles,
// passive forces, its own actuators, as they stand in the file), then the
// force set files' actuators, then the external loads.
std::vector<int> orderForceColumns(const Model& model, const StaticOptimizationRun& run) {
    const int na = static_cast<int>(run.actuators.size()), np = static_cast<int>(run.passiveLabels.size());
    std::vector<int> order;
    std::vector<char> placed(static_cast<std::size_t>(na), 0);
    for (const std::string& name : readForceSetNames(model.sourceFile)) {
        const auto a = std::find(run.actuators.begin(), run.actuators.end(), name);
        if (a != run.actuators.end()) {
            order.push_back(static_cast<int>(a - run.actuators.begin()));
            placed[static_cast<std::size_t>(order.back())] = 1;
            continue;
        }
        for (std::size_t k = 0; k < model.limitForces.size(); ++k)
            if (model.limitForces[k].name == name) order.push_back(na + static_cast<int>(2 * k)), order.push_back(na + static_cast<int>(2 * k) + 1);
    }
    for (int a = 0; a < na; ++a)
        if (!placed[static_cast<std::size_t>(a)]) order.push_back(a);
    for (int p = 0; p < np; ++p)
        if (std::find(order.begin(), order.end(), na + p) == order.end()) order.push_back(na + p);
    for (int e = 0; e < static_cast<int>(run.externalLabels.size()); ++e) order.push_back(na + np + e);
    return order;
}
}  // namespace

StaticOptimizationRun runStaticOptimizationTool(const Model& model, const StaticOptimizationSetup& setup, std::vector<std::string>* warnings) {
    if (setup.replaceForceSet || !setup.useModelForceSet)
        throw Error(setup.setupFile + ": replace_force_set true or use_model_force_set false would drop the model's muscles; "
                                      "only the model's force set plus the force set files is supported");
    StaticOptimizationSettings settings;
    settings.activationExponent = setup.activationExponent;
    settings.useMusclePhysiology = setup.useMusclePhysiology;
    const StaticOptimizationProblem problem = makeStaticOptimizationProblem(model, setup.forceSetFiles, settings, warnings);
    const AnalyzeStates states = prepareAnalyzeStates(model, setup, warnings);
    std::unique_ptr<ExternalLoads> loads;
    StaticOptimizationRun run;
    if (!setup.externalLoadsFile.empty()) {
        const ExternalLoadsSpec spec = readExternalLoads(setup.externalLoadsFile);
        loads = std::make_unique<ExternalLoads>(&model, spec, readTable(spec.dataFile));
        for (const ExternalForceSpec& f : spec.forces)
            for (const char* q : {"Fx", "Fy", "Fz", "px", "py", "pz", "Tx", "Ty", "Tz"}) run.externalLabels.push_back(f.appliedToBody + "_" + f.name + "_" + q);
    }

    run.actuators = problem.getActuatorNames();
    const auto na = static_cast<Eigen::Index>(problem.getNumActuators());
    run.time = states.time;
    run.activation.resize(run.time.size(), na);
    run.force.resize(run.time.size(), na);
    for (const auto& spring : model.limitForces) {
        run.passiveLabels.push_back(spring.name);
        run.passiveLabels.push_back("PotentialEnergy");
    }
    run.passive.resize(run.time.size(), static_cast<Eigen::Index>(run.passiveLabels.size()));
    run.external.resize(run.time.size(), static_cast<Eigen::Index>(run.externalLabels.size()));
    run.forceColumns = orderForceColumns(model, run);
    StaticOptimizationWorkspace ws(problem);
    KinematicsData kin(model);
    InverseDynamicsData id(model);
    Eigen::VectorXd q, qd, qdd, x(na), f(na);
    std::vector<AppliedLoad> applied;
    for (Eigen::Index r = 0; r < run.time.size(); ++r) {
        const double t = run.time[r];
        q = states.q.row(r).transpose();
        qd = states.qd.row(r).transpose();
        qdd = states.qdd.row(r).transpose();
        applied.clear();
        if (loads) loads->calcLoads(t, applied);
        const Eigen::VectorXd& tau = calcInverseDynamics(model, id, q, qd, qdd, applied);
        const auto s = std::chrono::steady_clock::now();
        run.status.push_back(solveStaticOptimization(problem, ws, q, qd, tau, x, f));
        run.solveSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - s).count();
        run.activation.row(r) = x.transpose();
        run.force.row(r) = f.transpose();
        for (std::size_t k = 0; k < model.limitForces.size(); ++k) {
            const auto& spring = model.limitForces[k];
            const auto c = static_cast<Eigen::Index>(2 * k);
            run.passive(r, c) = calcCoordinateLimitForce(spring, q[spring.coordinate], qd[spring.coordinate]);
            run.passive(r, c + 1) = calcCoordinateLimitPotentialEnergy(spring, q[spring.coordinate]);
        }
        if (!applied.empty()) {
            calcPositionKinematics(model, kin, q, false);
            for (std::size_t k = 0; k < applied.size(); ++k) {
                const AppliedLoad& l = applied[k];
                const auto& X = kin.X_GB;
                const Eigen::Vector3d force = X[static_cast<std::size_t>(l.forceFrame)].R * l.force;
                const Eigen::Vector3d torque = X[static_cast<std::size_t>(l.forceFrame)].R * l.torque;
                const Eigen::Vector3d pointG = l.hasPoint ? Eigen::Vector3d(X[static_cast<std::size_t>(l.pointFrame)] * l.point)
                                                          : Eigen::Vector3d(X[static_cast<std::size_t>(l.body)].p);
                const Eigen::Vector3d point = X[static_cast<std::size_t>(l.body)].inverse() * pointG;
                const auto c = static_cast<Eigen::Index>(9 * k);
                run.external.block<1, 3>(r, c) = force.transpose();
                run.external.block<1, 3>(r, c + 3) = point.transpose();
                run.external.block<1, 3>(r, c + 6) = torque.transpose();
            }
        }
    }
    return run;
}

SoToolRun runSoTool(const StaticOptimizationSetup& setup) {
    SoToolRun run;
    run.model = loadToolModel(setup.setupFile, setup.modelFile, "", &run.warnings);
    run.inputs = {setup.setupFile, run.model.sourceFile, setup.coordinatesFile, setup.externalLoadsFile};
    run.inputs.insert(run.inputs.end(), setup.forceSetFiles.begin(), setup.forceSetFiles.end());
    run.result = runStaticOptimizationTool(run.model, setup, &run.warnings);
    return run;
}

std::vector<std::string> writeSoOutputs(const SoToolRun& run, const StaticOptimizationSetup& setup) {
    const fs::path dir(setup.resultsDirectory);
    const std::vector<std::string> outputs = {(dir / (setup.toolName + "_StaticOptimization_activation.sto")).string(),
                                              (dir / (setup.toolName + "_StaticOptimization_force.sto")).string()};
    refuseOutputsOverInputs(outputs, run.inputs);
    writeToolTable(outputs[0], makeStaticOptimizationTable(run.result, false));
    writeToolTable(outputs[1], makeStaticOptimizationTable(run.result, true));
    return outputs;
}

Table makeStaticOptimizationTable(const StaticOptimizationRun& run, bool forces) {
    Table t;
    t.title = "Static Optimization";
    t.labels = run.actuators;
    t.time = run.time;
    if (!forces) {
        t.data = run.activation;
        return t;
    }
    t.title = "ModelForces";  // as OpenSim titles it
    t.labels.clear();
    t.data.resize(run.time.size(), static_cast<Eigen::Index>(run.forceColumns.size()));
    const int na = static_cast<int>(run.actuators.size()), np = static_cast<int>(run.passiveLabels.size());
    for (std::size_t k = 0; k < run.forceColumns.size(); ++k) {
        const int c = run.forceColumns[k];
        const auto out = static_cast<Eigen::Index>(k);
        if (c < na) t.labels.push_back(run.actuators[c]), t.data.col(out) = run.force.col(c);
        else if (c < na + np) t.labels.push_back(run.passiveLabels[c - na]), t.data.col(out) = run.passive.col(c - na);
        else t.labels.push_back(run.externalLabels[c - na - np]), t.data.col(out) = run.external.col(c - na - np);
    }
    return t;
}

}  // namespace rtmsk
