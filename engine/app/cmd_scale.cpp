// rtmsk scale: OpenSim's ScaleTool from its setup file.
#include <cstdio>

#include "cli.hpp"
#include "common/error.hpp"
#include "tools/scale_tool.hpp"

namespace rtmsk::cli {

int runScale(const Flags& flags) {
    if (!flags.has("setup")) throw Error("give --setup <scale_setup.xml> (an OpenSim ScaleTool setup)");
    const ScaleSetup setup = readScaleSetup(flags.get("setup"));
    ScaleToolOptions options;
    if (flags.has("out-dir")) options.outputDirectory = flags.get("out-dir");
    if (flags.has("model")) options.modelFile = flags.get("model");
    if (flags.has("static")) options.staticTrialFile = flags.get("static");
    const bool quiet = flags.has("quiet");

    std::fprintf(stderr, "scaling %s for '%s' (%.2f kg)\n", options.modelFile.empty() ? setup.modelFile.c_str() : options.modelFile.c_str(),
                 setup.toolName.c_str(), setup.mass);
    const ScaleToolResult r = runScaleTool(setup, options);
    if (!quiet)
        for (const auto& m : r.measurements) {
            if (!m.used) continue;
            std::printf("measurement %-12s factor %.6f", m.name.c_str(), m.factor);
            for (const auto& p : m.pairs)
                std::printf("   %s-%s model %.1f mm, measured %.1f mm", p.marker1.c_str(), p.marker2.c_str(), 1e3 * p.modelDistance,
                            1e3 * p.measuredDistance);
            std::printf("\n");
        }
    for (const auto& w : r.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
    std::printf("scale factors:");
    for (const auto& s : r.appliedScales) {
        if (s.factors.isOnes()) continue;
        if (s.factors.x() == s.factors.y() && s.factors.y() == s.factors.z()) std::printf(" %s %.4f", s.segment.c_str(), s.factors.x());
        else std::printf(" %s (%.4f %.4f %.4f)", s.segment.c_str(), s.factors.x(), s.factors.y(), s.factors.z());
    }
    std::printf("\nmass: %.3f kg generic -> %.3f kg; %d muscle/ligament path length(s) rescaled\n", r.genericMass, r.scaledMass,
                r.musclesRescaled);
    if (r.markersPlaced)
        std::printf("markers placed: %d moved; static-pose IK marker error RMS %.2f mm, max %.2f mm (%s)\n", r.markersMoved,
                    1e3 * r.placementRms, 1e3 * r.placementMax, r.placementWorstMarker.c_str());
    for (const auto& w : writeScaleOutputs(r, setup, options)) std::printf("wrote %s\n", w.c_str());
    return 0;
}

}  // namespace rtmsk::cli
