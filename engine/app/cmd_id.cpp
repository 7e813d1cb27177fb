// rtmsk id: offline inverse dynamics, reproducing OpenSim's ID tool from its
// setup file, or from explicit flags.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli.hpp"
#include "common/error.hpp"
#include "tools/id_tool.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk::cli {

int runId(int argc, char** argv) {
    const Flags flags = parseFlags(argc, argv, {"setup", "model", "coordinates", "external-loads", "c3d", "axes", "bodies", "min-load", "cutoff",
                                                "time-range", "out", "normalize", "height"},
                                   {"quiet"});
    if (flags.has("c3d") && flags.has("external-loads")) throw Error("give --external-loads or --c3d, not both");
    IdSetup setup;
    if (flags.has("setup")) setup = readIdSetup(flags.get("setup"));
    else if (!flags.has("model") || !flags.has("coordinates") || !flags.has("out"))
        throw Error("give --setup <file>, or --model, --coordinates and --out");
    if (flags.has("model")) setup.modelFile = flags.get("model");
    if (flags.has("coordinates")) setup.coordinatesFile = flags.get("coordinates");
    if (flags.has("external-loads")) setup.externalLoadsFile = flags.get("external-loads");
    if (flags.has("out")) setup.outputFile = flags.get("out");
    if (flags.has("cutoff") && !text::parseDoubleToken(flags.get("cutoff"), setup.cutoffHz))
        throw Error("--cutoff needs a number in Hz (negative: no filtering)");
    if (const auto tr = parseTimeRange(flags)) setup.timeRange = tr;
    const bool quiet = flags.has("quiet");
    LoadReport report;
    const Model model = loadOsimModel(setup.modelFile, &report);
    if (!quiet)
        for (const auto& w : report.warnings) std::fprintf(stderr, "%s\n", w.c_str());
    Table coordinates = readTable(setup.coordinatesFile);
    if (!coordinates.header.count("inDegrees") && setup.coordinatesInDegrees) coordinates.inDegrees = *setup.coordinatesInDegrees;
    std::unique_ptr<ExternalLoads> loads;
    if (flags.has("c3d")) {
        const C3dInput in = readC3dInput(flags, &model, quiet);
        if (!in.trial.plates.empty()) {
            loads = std::make_unique<ExternalLoads>(&model, makePlateExternalLoads(in.plateBodies, flags.get("c3d")), in.grf);
            std::fprintf(stderr, "external loads: %d plate(s) of %s\n", loads->getNumLoads(), flags.get("c3d").c_str());
        }
    } else if (!setup.externalLoadsFile.empty()) {
        const ExternalLoadsSpec spec = readExternalLoads(setup.externalLoadsFile);
        loads = std::make_unique<ExternalLoads>(&model, spec, readTable(spec.dataFile));
        std::fprintf(stderr, "external loads: %d from %s\n", loads->getNumLoads(), spec.dataFile.c_str());
    }
    std::vector<std::string> warnings;
    const IdResult r = runInverseDynamicsTool(model, coordinates, loads.get(), setup.cutoffHz, setup.timeRange, setup.coordinatesFile, &warnings,
                                                setup.forcesToExclude);
    if (!quiet)
        for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
    if (const auto dir = std::filesystem::path(setup.outputFile).parent_path(); !dir.empty()) std::filesystem::create_directories(dir);
    writeTable(setup.outputFile, makeGeneralizedForcesTable(model, r));
    double height = 0;
    if (flags.has("height") && (!text::parseDoubleToken(flags.get("height"), height) || !(height > 0)))
        throw Error("--height needs the subject's height in metres");
    const JointLoadScale scale = makeJointLoadScale(model, flags.get("normalize", "none"), height);
    const std::filesystem::path out(setup.outputFile);
    const std::string jointLoadsFile = (out.parent_path() / (out.stem().string() + "_joint_loads.sto")).string();
    writeTable(jointLoadsFile, makeJointLoadsTable(model, r, scale));
    const int nt = static_cast<int>(r.time.size());
    std::printf("frames: %d (%.3f to %.3f s), cut-off %s; solve %.2f us/frame\nwrote %s\n", nt, r.time[0], r.time[nt - 1],
                setup.cutoffHz >= 0 ? (std::to_string(setup.cutoffHz) + " Hz").c_str() : "none", 1e6 * r.solveSeconds / nt,
                setup.outputFile.c_str());
    std::printf("wrote %s (joint loads: %s)\n", jointLoadsFile.c_str(), scale.description.c_str());
    return 0;
}

}  // namespace rtmsk::cli
