#include "tools/ik_tool.hpp"

#include "trial/marker_clusters.hpp"

#include <chrono>
#include <algorithm>
#include <cmath>
#include <filesystem>

#include "common/error.hpp"

namespace rtmsk {

int IkTrialResult::countInvalid() const { return static_cast<int>((markersUsed.array() < minMarkers).count()); }

int IkTrialResult::countUnconverged() const {
    int n = 0;
    for (char c : converged) n += c ? 0 : 1;
    return n;
}

std::vector<int> selectFrames(const Eigen::VectorXd& time, const std::optional<std::pair<double, double>>& range,
                              const std::string& file) {
    std::vector<int> frames;
    const double slack = 1e-6;
    for (int i = 0; i < time.size(); ++i)
        if (!range || (time[i] >= range->first - slack && time[i] <= range->second + slack)) frames.push_back(i);
    if (frames.empty())
        throw makeError(file, 0, "no frame lies in the time range [" + std::to_string(range->first) + ", " +
                                     std::to_string(range->second) + "]; the data covers [" + std::to_string(time[0]) +
                                     ", " + std::to_string(time[time.size() - 1]) + "]");
    return frames;
}

namespace {
double coordinateTarget(const Model& model, const IkTaskSpec& spec, int coordinate, const Table* file, double t) {
    switch (spec.valueType) {
        case IkTaskSpec::ValueType::DefaultValue: return model.coordinates[coordinate].defaultValue;
        case IkTaskSpec::ValueType::ManualValue: return spec.manualValue;
        case IkTaskSpec::ValueType::FromFile: {
            const int col = file->requireColumn(spec.name, "coordinate file");
            // Linear interpolation in time.
            const auto& time = file->time;
            int k = 0;
            while (k + 2 < time.size() && time[k + 1] < t) ++k;
            const double a = time.size() > 1 ? std::clamp((t - time[k]) / (time[k + 1] - time[k]), 0.0, 1.0) : 0.0;
            double v = file->data(k, col) * (1 - a) + (time.size() > 1 ? file->data(k + 1, col) * a : 0.0);
            if (file->inDegrees && model.coordinates[coordinate].motionType == MotionType::Rotational) v *= M_PI / 180.0;
            return v;
        }
    }
    return 0;
}
}  // namespace

IkTrialResult runIkTrial(const Model& model, const MarkerTrajectories& trc, const IkTrialOptions& options,
                         const ProgressCallback& progress, std::vector<std::string>* warnings) {
    IkTaskBinding bind = bindIkTrial(model, trc, options);
    if (warnings) warnings->insert(warnings->end(), bind.warnings.begin(), bind.warnings.end());
    const IkProblem problem(model, bind.markerTasks, bind.coordinateTasks, options.settings);
    IkWorkspace ws(problem);
    const std::vector<int> frames = selectFrames(trc.time, options.timeRange, trc.sourceFile);
    const int nf = static_cast<int>(frames.size());
    const int nm = static_cast<int>(bind.markerTasks.size());

    IkTrialResult r;
    for (const auto& t : bind.markerTasks) r.markerNames.push_back(model.markers[t.marker].name);
    r.minMarkers = options.minMarkers >= 0 ? options.minMarkers : getDefaultMinMarkers(nm);
    r.time.resize(nf);
    r.q.resize(nf, model.getNumCoordinates());
    r.markerError.resize(nf, nm);
    if (options.markerLocations) r.markerLocations.resize(nf, 3 * nm);
    r.rmsError.resize(nf);
    r.maxError.resize(nf);
    r.weightedSquaredError.resize(nf);
    r.totalSquaredError.resize(nf);
    r.iterations.resize(nf);
    r.markersUsed.resize(nf);
    r.markersRejected.resize(nf);
    r.markersFilled = Eigen::VectorXi::Zero(nf);
    r.converged.assign(nf, 0);

    Eigen::Matrix3Xd obs(3, nm);
    std::optional<GapFillProblem> gaps;
    std::optional<GapFillData> gapData;
    std::vector<MarkerFill> fill(static_cast<std::size_t>(nm), MarkerFill::Observed);
    if (options.fillGaps) {
        gaps.emplace(makeGapFillProblem(bindMarkerClusters(model, r.markerNames), nm, *options.fillGaps));
        gapData.emplace(*gaps);
    }
    Eigen::VectorXd targets(static_cast<Eigen::Index>(bind.coordinateTasks.size()));
    KinematicsData kin(model);
    double seconds = 0;
    for (int f = 0; f < nf; ++f) {
        const int row = frames[f];
        const double t = trc.time[row];
        for (int i = 0; i < nm; ++i) obs.col(i) = trc.xyz.block<1, 3>(row, 3 * bind.sourceMarker[i]).transpose();
        for (std::size_t j = 0; j < bind.coordinateTasks.size(); ++j)
            targets[static_cast<Eigen::Index>(j)] =
                coordinateTarget(model, bind.coordinateTaskSpecs[j], bind.coordinateTasks[j].coordinate, options.coordinateFile, t);
        if (gaps) {
            fillMarkerGaps(*gaps, *gapData, t, obs, fill.data());
            for (int i = 0; i < nm; ++i) {
                const bool filled = fill[static_cast<std::size_t>(i)] == MarkerFill::Filled;
                ws.setMarkerWeightFactor(static_cast<std::size_t>(i), filled ? options.filledWeight : 1.0);
                r.markersFilled[f] += filled ? 1 : 0;
            }
        }
        const auto start = std::chrono::steady_clock::now();
        ws.setFrameTime(t);
        const IkFrameResult& res = solveIkFrame(problem, ws, obs, targets);
        seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        r.time[f] = t;
        r.q.row(f) = res.q.transpose();
        r.markerError.row(f) = res.markerError.transpose();
        r.rmsError[f] = res.rmsError;
        r.maxError[f] = res.maxError;
        r.weightedSquaredError[f] = res.weightedSquaredError;
        r.totalSquaredError[f] = res.totalSquaredError;
        r.markersUsed[f] = res.markersUsed;
        r.markersRejected[f] = res.outliers;
        r.iterations[f] = res.iterations;
        r.converged[f] = res.converged;
        if (options.markerLocations) {
            calcPositionKinematics(model, kin, res.q, false);
            for (int i = 0; i < nm; ++i)
                r.markerLocations.block<1, 3>(f, 3 * i) = calcMarkerLocation(model, kin, bind.markerTasks[i].marker).transpose();
        }
        if (progress) progress(f + 1, nf);
    }
    r.solveSeconds = seconds;
    return r;
}

Table makeCoordinatesTable(const Model& model, const Eigen::VectorXd& time, const Eigen::MatrixXd& q) {
    Table t;
    t.title = "Coordinates";
    t.inDegrees = true;
    t.time = time;
    t.data = q;
    for (int c = 0; c < model.getNumCoordinates(); ++c) {
        t.labels.push_back(model.coordinates[c].name);
        if (model.coordinates[c].motionType == MotionType::Rotational) t.data.col(c) *= 180.0 / M_PI;
    }
    return t;
}

Table makeIkMotionTable(const Model& model, const IkTrialResult& r) {
    Table t = makeCoordinatesTable(model, r.time, r.q);
    if (r.countInvalid() == 0) return t;
    t.labels.push_back(kIkValidColumn);
    t.data.conservativeResize(Eigen::NoChange, t.data.cols() + 1);
    for (int f = 0; f < r.getNumFrames(); ++f) t.data(f, t.data.cols() - 1) = r.markersUsed[f] >= r.minMarkers ? 1 : 0;
    return t;
}

std::vector<CoordinateAtBound> findCoordinatesAtBounds(const Model& model, const IkTrialResult& r, double fraction) {
    std::vector<CoordinateAtBound> out;
    int valid = 0;
    for (int f = 0; f < r.getNumFrames(); ++f) valid += r.markersUsed[f] >= r.minMarkers;
    if (valid == 0) return out;
    for (int c = 0; c < model.getNumCoordinates(); ++c) {
        const Coordinate& k = model.coordinates[static_cast<std::size_t>(c)];
        if (!k.clamped || k.locked) continue;
        // One that never moves (no marker observes it: the arms of a legs-only marker set) is not following anything.
        if (r.q.col(c).maxCoeff() - r.q.col(c).minCoeff() < 1e-9) continue;
        for (const bool upper : {false, true}) {
            const double bound = upper ? k.rangeMax : k.rangeMin;
            if (!std::isfinite(bound) || std::abs(bound) > 1e100) continue;
            int at = 0;
            for (int f = 0; f < r.getNumFrames(); ++f)
                if (r.markersUsed[f] >= r.minMarkers && std::abs(r.q(f, c) - bound) <= 1e-6 * (1 + std::abs(bound))) ++at;
            if (at > fraction * valid) out.push_back({c, upper, bound, static_cast<double>(at) / valid});
        }
    }
    return out;
}

Table makeMarkerErrorsTable(const IkTrialResult& r) {
    Table t;
    t.title = "Model Marker Errors from IK";
    t.time = r.time;
    t.labels = getMarkerErrorLabels();
    t.data.resize(r.getNumFrames(), kMarkerErrorValues);
    double row[kMarkerErrorValues];
    for (int f = 0; f < r.getNumFrames(); ++f) {
        fillMarkerErrorRow(r.totalSquaredError[f], r.rmsError[f], r.maxError[f], r.converged[static_cast<std::size_t>(f)], r.markersUsed[f],
                           r.markersRejected[f], r.markersUsed[f] >= r.minMarkers, r.markersFilled.size() ? r.markersFilled[f] : 0, row);
        for (int c = 0; c < kMarkerErrorValues; ++c) t.data(f, c) = row[c];
    }
    return t;
}

Table makeMarkerLocationsTable(const IkTrialResult& r) {
    Table t;
    t.title = "Model Marker Locations from IK";
    t.time = r.time;
    for (const auto& n : r.markerNames)
        for (const char* axis : {"_tx", "_ty", "_tz"}) t.labels.push_back(n + axis);
    t.data = r.markerLocations;
    return t;
}

IkToolRun runIkTool(const IkSetup& setup, const IkToolOptions& options) {
    IkToolRun run;
    run.model = loadToolModel(setup.setupFile, setup.modelFile, "", &run.warnings);
    run.inputs = {setup.setupFile, run.model.sourceFile, setup.coordinateFile};
    MarkerTrajectories markers;
    if (options.c3d) {
        markers = readC3dInput(*options.c3d, nullptr).markers;
        run.inputs.push_back(options.c3d->file);
    } else {
        if (setup.markerFile.empty()) throw makeError(setup.setupFile, 0, "names no <marker_file>; give the markers with --trc or --c3d");
        markers = readTrc(setup.markerFile);
        run.inputs.push_back(setup.markerFile);
    }
    Table coordinateFile;
    IkTrialOptions o;
    o.settings.accuracy = setup.accuracy;
    o.settings.constraintWeight = setup.constraintWeight;
    o.timeRange = setup.timeRange;
    o.tasks = setup.tasks;
    o.markerLocations = setup.reportMarkerLocations;
    o.minMarkers = options.minMarkers;
    o.fillGaps = options.fillGaps;
    if (!setup.coordinateFile.empty()) {
        coordinateFile = readTable(setup.coordinateFile);
        o.coordinateFile = &coordinateFile;
    }
    run.result = runIkTrial(run.model, markers, o, options.progress, &run.warnings);
    return run;
}

std::vector<std::string> writeIkOutputs(const IkToolRun& run, const IkSetup& setup) {
    namespace fs = std::filesystem;
    if (setup.outputMotionFile.empty()) throw makeError(setup.setupFile, 0, "no output file: give --out or <output_motion_file> in the setup");
    std::string name = setup.toolName;
    if (name.empty()) {
        name = fs::path(setup.outputMotionFile).stem().string();
        if (name.size() > 3 && name.compare(name.size() - 3, 3, "_ik") == 0) name.erase(name.size() - 3);
    }
    const fs::path results = setup.resultsDirectory.empty() ? fs::path(setup.outputMotionFile).parent_path() : fs::path(setup.resultsDirectory);
    std::vector<std::string> outputs = {setup.outputMotionFile};
    if (setup.reportErrors) outputs.push_back((results / (name + "_ik_marker_errors.sto")).string());
    if (setup.reportMarkerLocations) outputs.push_back((results / (name + "_ik_model_marker_locations.sto")).string());
    refuseOutputsOverInputs(outputs, run.inputs);
    writeToolTable(outputs[0], makeIkMotionTable(run.model, run.result));
    std::size_t k = 1;
    if (setup.reportErrors) writeToolTable(outputs[k++], makeMarkerErrorsTable(run.result));
    if (setup.reportMarkerLocations) writeToolTable(outputs[k++], makeMarkerLocationsTable(run.result));
    return outputs;
}

}  // namespace rtmsk
