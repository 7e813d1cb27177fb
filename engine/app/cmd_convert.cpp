// rtmsk convert <trial.c3d>: a C3D as the files OpenSim's tools read (TRC,
// ground-reaction .mot, ExternalLoads XML), and the C3D input of `rtmsk ik`
// and `rtmsk id`, which share its choices (axes, which foot each plate is under).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "cli.hpp"
#include "common/error.hpp"
#include "common/text.hpp"

namespace rtmsk::cli {

namespace {
std::vector<std::string> splitBodies(const std::string& list) {
    std::vector<std::string> out;
    std::stringstream in(list);
    for (std::string item; std::getline(in, item, ',');) out.push_back(item == "-" || item == "none" ? "" : item);
    return out;
}
}  // namespace

C3dInput readC3dInput(const Flags& flags, const Model* model, bool quiet) {
    C3dInput in;
    in.trial = readC3d(flags.get("c3d"));
    in.labToModel = parseLabAxes(flags.get("axes"), "--axes");
    in.markers = makeMarkerTrajectories(in.trial, in.labToModel);
    double minLoad = 0;
    if (flags.has("min-load") && (!text::parseDoubleToken(flags.get("min-load"), minLoad) || minLoad < 0))
        throw Error("--min-load needs a force in newtons (0 or more), got '" + flags.get("min-load") + "'");
    in.grf = makeGroundReactionTable(in.trial, in.labToModel, minLoad);
    const std::size_t plates = in.trial.plates.size();
    if (flags.has("bodies")) {
        in.plateBodies = splitBodies(flags.get("bodies"));
        if (in.plateBodies.size() != plates)
            throw Error("--bodies names " + std::to_string(in.plateBodies.size()) + " bodies, but " + in.trial.sourceFile + " has " +
                        std::to_string(plates) + " plates (use - for a plate to leave out)");
        for (const std::string& b : in.plateBodies)
            if (model && !b.empty() && model->findBody(b) < 0) throw Error("--bodies: the model has no body '" + b + "'");
    } else if (model && plates > 0) {
        const ExternalLoadsSpec unassigned = makePlateExternalLoads(std::vector<std::string>(plates, "?"), "");
        const std::vector<FootAssignment> feet = assignLoadsToFeet(*model, in.markers, findGroundLoadTracks(unassigned, in.grf));
        for (std::size_t p = 0; p < plates; ++p) {
            const FootAssignment& a = feet[p];
            in.plateBodies.push_back(a.body);
            if (quiet) continue;
            if (a.body.empty()) {
                std::fprintf(stderr, "plate %zu: never carries 50 N; left out\n", p + 1);
                continue;
            }
            std::fprintf(stderr, "plate %zu -> %s (foot markers %.0f mm from its centre of pressure on average over %d frames; "
                                 "the other foot %.0f mm)%s\n",
                         p + 1, a.body.c_str(), 1e3 * a.meanDistance, a.contactFrames, 1e3 * a.runnerUpDistance,
                         a.runnerUpDistance < 1.5 * a.meanDistance ? ": AMBIGUOUS, check it or give --bodies" : "");
        }
    }
    return in;
}

int runConvert(int argc, char** argv) {
    if (argc < 1 || std::string(argv[0]).rfind("--", 0) == 0) throw Error("usage: rtmsk convert <trial.c3d> [options] (rtmsk convert --help)");
    std::vector<char*> args(argv + 1, argv + argc);
    Flags flags = parseFlags(static_cast<int>(args.size()), args.data(), {"out-dir", "axes", "model", "bodies", "min-load"}, {"quiet"});
    flags.values["c3d"] = argv[0];
    const bool quiet = flags.has("quiet");
    namespace fs = std::filesystem;
    std::optional<Model> model;
    if (flags.has("model")) model = loadOsimModel(flags.get("model"));
    const C3dInput in = readC3dInput(flags, model ? &*model : nullptr, quiet);
    const fs::path dir = flags.get("out-dir", fs::path(argv[0]).parent_path().string());
    if (!dir.empty()) fs::create_directories(dir);
    const std::string stem = fs::path(argv[0]).stem().string();
    const std::string trc = (dir / (stem + ".trc")).string(), grf = (dir / (stem + "_grf.mot")).string();
    writeTrc(trc, in.markers);
    std::printf("wrote %s: %zu markers, %d frames at %g Hz (m, %s)\n", trc.c_str(), in.markers.names.size(), in.markers.getNumFrames(),
                in.markers.dataRate, flags.has("axes") ? ("model axes " + flags.get("axes")).c_str() : "the lab's axes");
    if (in.trial.plates.empty()) {
        std::printf("no force plates in %s\n", argv[0]);
        return 0;
    }
    writeTable(grf, in.grf);
    std::printf("wrote %s: %zu plates, %ld samples at %g Hz (the ground's load on the subject: N, m, N m)\n", grf.c_str(), in.trial.plates.size(),
                static_cast<long>(in.grf.time.size()), in.trial.getAnalogRate());
    if (in.plateBodies.empty()) {
        std::printf("no ExternalLoads written: give --model (each plate then goes to the foot nearest its centre of pressure) or --bodies\n");
        return 0;
    }
    const std::string xml = (dir / (stem + "_external_loads.xml")).string();
    writeExternalLoads(xml, makePlateExternalLoads(in.plateBodies, grf));
    std::printf("wrote %s\n", xml.c_str());
    return 0;
}

}  // namespace rtmsk::cli
