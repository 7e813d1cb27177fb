#include "tools/gap_fill_tool.hpp"

#include <filesystem>

#include "common/error.hpp"
#include "parsers/osim/osim_loader.hpp"

namespace rtmsk {

namespace fs = std::filesystem;

GapFillToolRun runGapFillTool(const GapFillToolOptions& options) {
    GapFillToolRun run;
    std::optional<Model> model;
    if (!options.modelFile.empty()) {
        LoadReport report;
        model.emplace(loadOsimModel(options.modelFile, &report));
        run.warnings = report.warnings;
        run.inputs.push_back(options.modelFile);
    }
    if (options.c3d) {
        run.original = readC3dInput(*options.c3d, model ? &*model : nullptr).markers;
        run.inputs.push_back(options.c3d->file);
    } else {
        run.original = readTrc(options.trcFile);
        run.inputs.push_back(options.trcFile);
    }
    if (options.method == GapFillMethod::Cluster && !model)
        throw Error("rtmsk fill: the cluster method places a marker from the others on its body: give the model (--model m.osim), or "
                    "--method lowrank or spline");
    run.fill = fillTrialGaps(run.original, options.method, options.settings, model ? &*model : nullptr);
    const auto gaps = findMarkerGaps(run.original);
    for (std::size_t m = 0; m < gaps.size(); ++m) {
        if (gaps[m].empty()) continue;
        MarkerGapReport r;
        r.name = run.original.names[m];
        r.gaps = static_cast<int>(gaps[m].size());
        for (const auto& [first, last] : gaps[m]) {
            r.missingFrames += last - first + 1;
            const double before = first > 0 ? run.original.time[first - 1] : run.original.time[first];
            const double after = last + 1 < run.original.getNumFrames() ? run.original.time[last + 1] : run.original.time[last];
            r.longestGapS = std::max(r.longestGapS, after - before);
        }
        for (int f = 0; f < run.original.getNumFrames(); ++f)
            r.filledFrames += run.fill.status[static_cast<std::size_t>(f)][m] == MarkerFill::Filled ? 1 : 0;
        run.markers.push_back(r);
    }
    return run;
}

std::vector<std::string> writeGapFillOutputs(const GapFillToolRun& run, const GapFillToolOptions& options, const std::string& out) {
    const std::string input = options.c3d ? options.c3d->file : options.trcFile;
    const fs::path path = out.empty() ? fs::path(input).parent_path() / (fs::path(input).stem().string() + "_filled.trc") : fs::path(out);
    refuseOutputsOverInputs({path.string()}, run.inputs);
    if (!path.parent_path().empty()) fs::create_directories(path.parent_path());
    writeTrc(path.string(), run.fill.filled);
    return {path.string()};
}

}  // namespace rtmsk
