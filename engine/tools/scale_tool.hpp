#pragma once
// OpenSim's ScaleTool, run from its setup file unmodified:
//  1. GenericModelMaker: the generic model, its markers replaced and extended
//     by the setup's marker set.
//  2. ModelScaler: per-body XYZ factors from marker-pair measurements on the
//     static trial and from manual scales, in scaling_order; then the model is
//     scaled as OpenSim's Model::scale does it: joint frames, translation
//     functions, markers, path points, wrap objects, geometry, mass centres and
//     inertias (OpenSim's cylinder rule for unequal factors), masses to the
//     subject's (keeping the distribution when asked), and each muscle's
//     optimal fibre and tendon slack lengths (ligament and spring resting
//     lengths) by the change of its path length in the default pose.
//  3. MarkerPlacer: IK of the static pose (the trial averaged over the time
//     range) with the placer's tasks, then every marker not marked fixed moved
//     onto its measured place.
// The model is edited in its own XML document, so everything rtmsk does not
// model (geometry, muscles, controllers) comes through untouched; the output
// keeps the input's format version (OpenSim reads every one).
#include <string>
#include <vector>

#include <Eigen/Core>

#include "io/table_io.hpp"
#include "parsers/setup/scale_setup.hpp"

namespace rtmsk {

struct ScaleToolOptions {
    std::string outputDirectory;  // "": the setup's own output paths
    std::string modelFile;        // "": the setup's generic model
    std::string staticTrialFile;  // "": the setup's marker files (TRC)
    // Place the markers in this pose (model units, every coordinate) instead
    // of solving the static-pose IK: to reproduce another tool's placement
    // from its static-pose motion.
    Eigen::VectorXd staticPose;
};

struct MeasurementResult {
    std::string name;
    double factor = 1;  // mean over the pairs of measured / model distance
    bool used = false;
    std::string whyNotUsed;
    struct Pair {
        std::string marker1, marker2;
        double modelDistance = 0, measuredDistance = 0;  // m
    };
    std::vector<Pair> pairs;
};

struct ScaleToolResult {
    std::vector<SegmentScale> appliedScales;  // one per frame, as OpenSim writes them
    std::vector<MeasurementResult> measurements;
    double genericMass = 0, scaledMass = 0;
    int musclesRescaled = 0;
    bool markersPlaced = false;
    int markersMoved = 0;
    double placementRms = 0, placementMax = 0;  // m, the static pose's marker errors before the markers moved
    std::string placementWorstMarker;
    Eigen::VectorXd staticPose;  // model units
    std::vector<std::string> warnings;
    std::vector<std::string> inputs;  // the files read
    // What writeScaleOutputs writes, where the setup asks for it (empty: nothing to write).
    std::string scaledModel, placedModel, markerSet;  // OpenSim model and marker set files, as text
    Table staticPoseMotion;                            // time empty: none
};

// The work; writes nothing.
ScaleToolResult runScaleTool(const ScaleSetup& setup, const ScaleToolOptions& options = {});
// The setup's outputs (in options.outputDirectory when given): scaled model,
// applied scale set, placed model, static-pose motion, marker set. Refuses
// one that would overwrite an input. Returns the paths written.
std::vector<std::string> writeScaleOutputs(const ScaleToolResult& result, const ScaleSetup& setup, const ScaleToolOptions& options = {});

}  // namespace rtmsk
