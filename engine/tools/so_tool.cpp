#include "tools/so_tool.hpp"

#include <chrono>

#include "common/error.hpp"
#include "parsers/setup/external_loads_setup.hpp"
#include "tools/external_loads.hpp"
#include "tools/id_tool.hpp"

namespace rtmsk {

int StaticOptimizationRun::countUnconverged() const {
    int n = 0;
    for (const auto& s : status) n += s.converged ? 0 : 1;
    return n;
}

std::vector<ReserveActuator> bindReserves(const Model& model, const std::vector<ActuatorSpec>& specs) {
    std::vector<ReserveActuator> out;
    const auto body = [&](const ActuatorSpec& s, const std::string& name) {
        const int b = model.findBody(name);
        if (b < 0) throw Error("actuator '" + s.name + "' names body '" + name + "', which " + model.sourceFile + " does not have");
        return b;
    };
    for (const auto& s : specs) {
        ReserveActuator a;
        a.name = s.name;
        a.optimalForce = s.optimalForce;
        a.minControl = s.minControl;
        a.maxControl = s.maxControl;
        if (s.kind == ActuatorSpec::Kind::Coordinate) {
            a.coordinate = model.findCoordinate(s.coordinate);
            if (a.coordinate < 0)
                throw Error("coordinate actuator '" + s.name + "' names coordinate '" + s.coordinate + "', which " + model.sourceFile + " does not have");
        } else if (s.kind == ActuatorSpec::Kind::Point) {
            a.kind = ReserveActuator::Kind::Point;
            a.body = body(s, s.body);
            a.point = s.point;
            a.pointIsGlobal = s.pointIsGlobal;
            a.direction = s.direction.normalized();
            a.forceIsGlobal = s.forceIsGlobal;
        } else {
            a.kind = ReserveActuator::Kind::Torque;
            a.body = body(s, s.bodyA);
            a.bodyB = body(s, s.bodyB);
            a.direction = s.axis.normalized();
            a.torqueIsGlobal = s.torqueIsGlobal;
        }
        out.push_back(a);
    }
    return out;
}

StaticOptimizationProblem makeStaticOptimizationProblem(const Model& model, const std::vector<std::string>& actuatorFiles,
                                                        const StaticOptimizationSettings& settings) {
    std::vector<ActuatorSpec> specs = readActuators(model.sourceFile);
    for (const auto& f : actuatorFiles) {
        const auto more = readActuators(f);
        specs.insert(specs.end(), more.begin(), more.end());
    }
    if (model.muscles.empty() && specs.empty()) throw Error(model.sourceFile + " has no muscles and no actuators are given");
    return StaticOptimizationProblem(model, bindReserves(model, specs), settings);
}

StaticOptimizationRun runStaticOptimizationTool(const Model& model, const StaticOptimizationSetup& setup, std::vector<std::string>* warnings) {
    if (setup.replaceForceSet || !setup.useModelForceSet)
        throw Error(setup.setupFile + ": replace_force_set true or use_model_force_set false would drop the model's muscles; "
                                      "only the model's force set plus the force set files is supported");
    StaticOptimizationSettings settings;
    settings.activationExponent = setup.activationExponent;
    settings.useMusclePhysiology = setup.useMusclePhysiology;
    const StaticOptimizationProblem problem = makeStaticOptimizationProblem(model, setup.forceSetFiles, settings);

    const Table coordinates = readTable(setup.coordinatesFile);
    const CoordinateTrajectories traj = prepareCoordinates(model, coordinates, setup.cutoffHz, setup.coordinatesFile, warnings);
    std::unique_ptr<ExternalLoads> loads;
    if (!setup.externalLoadsFile.empty()) {
        const ExternalLoadsSpec spec = readExternalLoads(setup.externalLoadsFile);
        loads = std::make_unique<ExternalLoads>(&model, spec, readTable(spec.dataFile));
    }
    const double start = std::max(setup.startTime, setup.initialTime), end = std::min(setup.endTime, setup.finalTime);
    constexpr double kSlack = 1e-9;
    std::vector<double> times;
    int first = -1;
    for (Eigen::Index i = 0; i < traj.time.size(); ++i)
        if (traj.time[i] <= start + kSlack) first = static_cast<int>(i);
    if (first < 0) first = 0;
    for (Eigen::Index i = first; i < traj.time.size() && traj.time[i] <= end + kSlack; i += setup.stepInterval) times.push_back(traj.time[i]);
    if (times.empty()) throw Error(setup.setupFile + ": no coordinate sample between " + std::to_string(start) + " and " + std::to_string(end) + " s");

    StaticOptimizationRun run;
    run.actuators = problem.getActuatorNames();
    const auto na = static_cast<Eigen::Index>(problem.getNumActuators());
    run.time = Eigen::Map<const Eigen::VectorXd>(times.data(), static_cast<Eigen::Index>(times.size()));
    run.activation.resize(run.time.size(), na);
    run.force.resize(run.time.size(), na);
    StaticOptimizationWorkspace ws(problem);
    InverseDynamicsData id(model);
    const int n = model.getNumCoordinates();
    Eigen::VectorXd q(n), qd(n), qdd(n), x(na), f(na);
    std::vector<AppliedLoad> applied;
    for (Eigen::Index r = 0; r < run.time.size(); ++r) {
        const double t = run.time[r];
        traj.calc(model, t, q, qd, qdd);
        applied.clear();
        if (loads) loads->calcLoads(t, applied);
        const Eigen::VectorXd& tau = calcInverseDynamics(model, id, q, qd, qdd, applied);
        const auto s = std::chrono::steady_clock::now();
        run.status.push_back(solveStaticOptimization(problem, ws, q, qd, tau, x, f));
        run.solveSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - s).count();
        run.activation.row(r) = x.transpose();
        run.force.row(r) = f.transpose();
    }
    return run;
}

Table makeStaticOptimizationTable(const StaticOptimizationRun& run, bool forces) {
    Table t;
    t.title = "Static Optimization";
    t.labels = run.actuators;
    t.time = run.time;
    t.data = forces ? run.force : run.activation;
    return t;
}

}  // namespace rtmsk
