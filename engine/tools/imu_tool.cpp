#include "tools/imu_tool.hpp"

#include <Eigen/Eigenvalues>
#include <tinyxml2.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "common/error.hpp"
#include "multibody/kinematics.hpp"
#include "parsers/xml_util.hpp"
#include "tools/ik_tool.hpp"

namespace rtmsk {

using tinyxml2::XMLElement;

GroundOrientations toGroundOrientations(const QuaternionTable& table, const Eigen::Matrix3d& R_GW) {
    GroundOrientations g;
    g.sensors = table.table.labels;
    g.time = table.table.time;
    g.R_GS.reserve(table.orientations.size());
    for (const auto& q : table.orientations)
        g.R_GS.push_back(std::isnan(q.w()) ? Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN()) : Eigen::Matrix3d(R_GW * q.toRotationMatrix()));
    return g;
}

namespace {

int findSensor(const GroundOrientations& g, const std::string& name) {
    for (std::size_t i = 0; i < g.sensors.size(); ++i)
        if (g.sensors[i] == name) return static_cast<int>(i);
    return -1;
}

}  // namespace

ImuPlacerResult runImuPlacer(const Model& model, const ImuPlacerSetup& setup) {
    const QuaternionTable table = readQuaternionTable(setup.orientationsFile);
    const GroundOrientations g = toGroundOrientations(table, makeSensorToOpenSim(setup.sensorToOpenSim));
    std::vector<Eigen::Matrix3d> first(g.sensors.size());
    for (std::size_t s = 0; s < g.sensors.size(); ++s) first[s] = g.at(0, s);
    try {
        return placeImus(model, g.sensors, first, setup.baseImuLabel, setup.baseHeadingAxis);
    } catch (const Error& e) {
        throw makeError(setup.orientationsFile, table.table.rowLines.at(0), std::string("calibration row: ") + e.what());
    }
}

ImuIkResult runImuIk(const Model& model, const ImuIkSetup& setup, std::vector<std::string>* warnings) {
    if (model.imus.empty()) throw Error(model.sourceFile + " has no IMUs: calibrate it first (rtmsk imu place)");
    const QuaternionTable table = readQuaternionTable(setup.orientationsFile);
    const GroundOrientations g = toGroundOrientations(table, makeSensorToOpenSim(setup.sensorToOpenSim));
    std::vector<int> imus(model.imus.size());
    for (std::size_t i = 0; i < imus.size(); ++i) imus[i] = static_cast<int>(i);
    std::stable_sort(imus.begin(), imus.end(), [&](int a, int b) { return model.imus[static_cast<std::size_t>(a)].body < model.imus[static_cast<std::size_t>(b)].body; });
    std::vector<OrientationTask> tasks;
    std::vector<std::size_t> column;
    ImuIkResult r;
    for (int i : imus) {
        const std::string& name = model.imus[static_cast<std::size_t>(i)].name;
        const int c = findSensor(g, name);
        if (c < 0) {
            if (warnings) warnings->push_back(setup.orientationsFile + " has no column for the model's IMU '" + name + "'; it is not tracked");
            continue;
        }
        OrientationTask t;
        t.imu = i;
        for (const auto& [sensor, weight] : setup.weights)
            if (sensor == name) t.weight = weight;
        tasks.push_back(t);
        column.push_back(static_cast<std::size_t>(c));
        r.sensors.push_back(name);
    }
    if (tasks.empty()) throw makeError(setup.orientationsFile, 0, "no column names an IMU of " + model.sourceFile);
    IkSettings settings;
    settings.accuracy = setup.accuracy;
    const IkProblem problem(model, {}, {}, settings, tasks);
    IkWorkspace ws(problem);
    std::vector<Eigen::Index> rows;
    for (Eigen::Index i = 0; i < g.time.size(); ++i)
        if (!setup.timeRange || (g.time[i] >= setup.timeRange->first && g.time[i] <= setup.timeRange->second)) rows.push_back(i);
    if (rows.empty()) throw makeError(setup.orientationsFile, 0, "no row within the time range");
    const auto frames = static_cast<Eigen::Index>(rows.size());
    r.time.resize(frames);
    r.q.resize(frames, model.getNumCoordinates());
    r.orientationError.resize(frames, static_cast<Eigen::Index>(tasks.size()));
    r.objective.resize(frames);
    r.iterations.resize(frames);
    const Eigen::Matrix3Xd noMarkers(3, 0);
    const Eigen::VectorXd noTargets(0);
    std::vector<Eigen::Matrix3d> measured(tasks.size());
    for (Eigen::Index f = 0; f < frames; ++f) {
        for (std::size_t k = 0; k < tasks.size(); ++k) measured[k] = g.at(rows[static_cast<std::size_t>(f)], column[k]);
        const auto t0 = std::chrono::steady_clock::now();
        ws.setFrameTime(g.time[rows[static_cast<std::size_t>(f)]]);
        const IkFrameResult& res = solveIkFrame(problem, ws, noMarkers, noTargets, measured);
        r.solveSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        r.time[f] = g.time[rows[static_cast<std::size_t>(f)]];
        r.q.row(f) = res.q.transpose();
        r.orientationError.row(f) = res.orientationError.transpose();
        r.objective[f] = res.objective;
        r.iterations[f] = res.iterations;
        r.unconverged += res.converged ? 0 : 1;
    }
    return r;
}

Table makeOrientationErrorsTable(const ImuIkResult& r) {
    return makeTable("OrientationErrors", r.sensors, r.time, r.orientationError);
}

ImuPlaceToolRun runImuPlaceTool(const ImuPlacerSetup& setup) {
    ImuPlaceToolRun run;
    run.model = loadToolModel(setup.setupFile, setup.modelFile, "", &run.warnings);
    run.inputs = {setup.setupFile, run.model.sourceFile, setup.orientationsFile};
    run.placed = runImuPlacer(run.model, setup);
    for (const auto& u : run.placed.unmatched) run.warnings.push_back("column '" + u + "' names no body of the model (<body>_imu); not placed");
    return run;
}

std::string getCalibratedModelFile(const ImuPlacerSetup& setup) {
    if (!setup.outputModelFile.empty()) return setup.outputModelFile;
    return "calibrated_" + std::filesystem::path(setup.modelFile).filename().string();
}

std::vector<std::string> writeImuPlaceOutputs(const ImuPlaceToolRun& run, const ImuPlacerSetup& setup) {
    const std::vector<std::string> outputs = {getCalibratedModelFile(setup)};
    refuseOutputsOverInputs(outputs, run.inputs);
    writeCalibratedModel(run.model.sourceFile, run.placed.imus, run.model, outputs[0]);
    return outputs;
}

ImuIkToolRun runImuIkTool(const ImuIkSetup& setup) {
    ImuIkToolRun run;
    run.model = loadToolModel(setup.setupFile, setup.modelFile, "", &run.warnings);
    run.inputs = {setup.setupFile, run.model.sourceFile, setup.orientationsFile};
    run.result = runImuIk(run.model, setup, &run.warnings);
    return run;
}

std::vector<std::string> writeImuIkOutputs(const ImuIkToolRun& run, const ImuIkSetup& setup) {
    namespace fs = std::filesystem;
    const fs::path dir = setup.resultsDirectory.empty() ? fs::path(".") : fs::path(setup.resultsDirectory);
    const std::string name = setup.outputMotionFile.empty() ? "ik_" + fs::path(setup.orientationsFile).stem().string() + ".mot" : setup.outputMotionFile;
    std::vector<std::string> outputs = {(dir / name).string()};
    if (setup.reportErrors) outputs.push_back((dir / (fs::path(name).stem().string() + "_orientationErrors.sto")).string());
    refuseOutputsOverInputs(outputs, run.inputs);
    writeToolTable(outputs[0], makeCoordinatesTable(run.model, run.result.time, run.result.q));
    if (setup.reportErrors) writeToolTable(outputs[1], makeOrientationErrorsTable(run.result));
    return outputs;
}

}  // namespace rtmsk
