#include "tools/c3d_input.hpp"

#include <cstdio>
#include <filesystem>

#include "common/error.hpp"
#include "tools/tool_support.hpp"

namespace rtmsk {

C3dInput readC3dInput(const C3dInputOptions& options, const Model* model) {
    C3dInput in;
    in.trial = readC3d(options.file);
    in.labToModel = parseLabAxes(options.axes, "--axes");
    in.markers = makeMarkerTrajectories(in.trial, in.labToModel);
    if (!(options.minLoadN >= 0)) throw Error("--min-load needs a force in newtons (0 or more)");
    in.grf = makeGroundReactionTable(in.trial, in.labToModel, options.minLoadN);
    const std::size_t plates = in.trial.plates.size();
    if (!options.bodies.empty()) {
        in.plateBodies = options.bodies;
        if (in.plateBodies.size() != plates)
            throw Error("--bodies names " + std::to_string(in.plateBodies.size()) + " bodies, but " + in.trial.sourceFile + " has " +
                        std::to_string(plates) + " plates (use - for a plate to leave out)");
        for (const std::string& b : in.plateBodies)
            if (model && !b.empty() && model->findBody(b) < 0) throw Error("--bodies: the model has no body '" + b + "'");
    } else if (model && plates > 0) {
        const ExternalLoadsSpec unassigned = makePlateExternalLoads(std::vector<std::string>(plates, "?"), "");
        in.feet = assignLoadsToFeet(*model, in.markers, findGroundLoadTracks(unassigned, in.grf));
        for (const FootAssignment& a : in.feet) in.plateBodies.push_back(a.body);
    }
    return in;
}

std::vector<std::string> describeFootAssignments(const C3dInput& in) {
    std::vector<std::string> lines;
    for (std::size_t p = 0; p < in.feet.size(); ++p) {
        const FootAssignment& a = in.feet[p];
        char line[400];
        if (a.body.empty())
            std::snprintf(line, sizeof line, "plate %zu: never carries 50 N; left out", p + 1);
        else
            std::snprintf(line, sizeof line,
                          "plate %zu -> %s (foot markers %.0f mm from its centre of pressure on average over %d frames; the other foot %.0f mm)%s",
                          p + 1, a.body.c_str(), 1e3 * a.meanDistance, a.contactFrames, 1e3 * a.runnerUpDistance,
                          a.runnerUpDistance < 1.5 * a.meanDistance ? ": AMBIGUOUS, check it or give --bodies" : "");
        lines.emplace_back(line);
    }
    return lines;
}

ExternalLoadsSpec makeC3dExternalLoads(const C3dInput& in) { return makePlateExternalLoads(in.plateBodies, in.trial.sourceFile); }

ConvertToolRun runConvertTool(const C3dInputOptions& options, const std::string& modelFile) {
    ConvertToolRun run;
    run.inputs = {options.file, modelFile};
    if (modelFile.empty()) {
        run.input = readC3dInput(options, nullptr);
    } else {
        const Model model = loadToolModel("", modelFile, "");
        run.input = readC3dInput(options, &model);
    }
    run.notes = describeFootAssignments(run.input);
    return run;
}

std::vector<std::string> writeConvertOutputs(const ConvertToolRun& run, const std::string& dir) {
    namespace fs = std::filesystem;
    const C3dInput& in = run.input;
    const fs::path folder = dir.empty() ? fs::path(in.trial.sourceFile).parent_path() : fs::path(dir);
    const std::string stem = fs::path(in.trial.sourceFile).stem().string();
    const std::string trc = (folder / (stem + ".trc")).string(), grf = (folder / (stem + "_grf.mot")).string(),
                      xml = (folder / (stem + "_external_loads.xml")).string();
    std::vector<std::string> outputs = {trc};
    if (!in.trial.plates.empty()) outputs.push_back(grf);
    if (!in.trial.plates.empty() && !in.plateBodies.empty()) outputs.push_back(xml);
    refuseOutputsOverInputs(outputs, run.inputs);
    if (!folder.empty()) fs::create_directories(folder);
    writeTrc(trc, in.markers);
    if (outputs.size() > 1) writeTable(grf, in.grf);
    if (outputs.size() > 2) writeExternalLoads(xml, makePlateExternalLoads(in.plateBodies, grf));
    return outputs;
}

}  // namespace rtmsk
