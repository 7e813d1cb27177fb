// rtmsk convert <trial.c3d>: a C3D as the files OpenSim's tools read (TRC,
// ground-reaction .mot, ExternalLoads XML), and the C3D input of `rtmsk ik`
// and `rtmsk id`, which share its choices (axes, which foot each plate is under).
#include <cmath>
#include <cstdio>
#include <filesystem>


#include "cli.hpp"
#include "common/error.hpp"
#include "common/text.hpp"

namespace rtmsk::cli {

C3dInputOptions getC3dInputOptions(const Flags& flags) {
    C3dInputOptions o;
    o.file = flags.get("c3d");
    o.axes = flags.get("axes");
    if (flags.has("min-load") && !((o.minLoadN = getNumber(flags, "min-load")) >= 0))
        throw Error("--min-load needs a force in newtons (0 or more), got '" + flags.get("min-load") + "'");
    for (const std::string& body : flags.getList("bodies")) o.bodies.push_back(body == "-" || body == "none" ? "" : body);
    return o;
}

C3dInput readC3dInput(const Flags& flags, const Model* model, bool quiet) {
    C3dInput in = readC3dInput(getC3dInputOptions(flags), model);
    if (!quiet)
        for (const std::string& line : describeFootAssignments(in)) std::fprintf(stderr, "%s\n", line.c_str());
    return in;
}

int runConvert(const Flags& given) {
    Flags flags = given;
    const std::string c3d = flags.getOperand(0);
    flags.values["c3d"] = {c3d};
    const bool quiet = flags.has("quiet");
    const ConvertToolRun run = runConvertTool(getC3dInputOptions(flags), flags.get("model"));
    if (!quiet)
        for (const std::string& line : run.notes) std::fprintf(stderr, "%s\n", line.c_str());
    const C3dInput& in = run.input;
    const std::vector<std::string> written = writeConvertOutputs(run, flags.get("out-dir"));
    std::printf("wrote %s: %zu markers, %d frames at %g Hz (m, %s)\n", written[0].c_str(), in.markers.names.size(), in.markers.getNumFrames(),
                in.markers.dataRate, flags.has("axes") ? ("model axes " + flags.get("axes")).c_str() : "the lab's axes");
    if (in.trial.plates.empty()) {
        std::printf("no force plates in %s\n", c3d.c_str());
        return 0;
    }
    std::printf("wrote %s: %zu plates, %ld samples at %g Hz (the ground's load on the subject: N, m, N m)\n", written[1].c_str(),
                in.trial.plates.size(), static_cast<long>(in.grf.time.size()), in.trial.getAnalogRate());
    if (written.size() < 3) {
        std::printf("no ExternalLoads written: give --model (each plate then goes to the foot nearest its centre of pressure) or --bodies\n");
        return 0;
    }
    std::printf("wrote %s\n", written[2].c_str());
    return 0;
}

}  // namespace rtmsk::cli
