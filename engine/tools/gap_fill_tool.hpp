#pragma once
// rtmsk fill: a trial's marker gaps filled (trial/marker_gaps.hpp), written
// as a TRC, with what was missing and filled per marker
// (tools/tool_support.hpp's contract).
#include <optional>
#include <string>
#include <vector>

#include "tools/c3d_input.hpp"
#include "tools/tool_support.hpp"
#include "trial/marker_gaps.hpp"

namespace rtmsk {

struct GapFillToolOptions {
    std::string trcFile;                 // the markers, or
    std::optional<C3dInputOptions> c3d;  // a C3D's
    std::string modelFile;               // the markers' bodies (cluster)
    GapFillMethod method = GapFillMethod::Cluster;
    GapFillSettings settings;
};

struct MarkerGapReport {
    std::string name;
    int gaps = 0, missingFrames = 0, filledFrames = 0;
    double longestGapS = 0;
};

struct GapFillToolRun {
    MarkerTrajectories original;
    TrialGapFill fill;
    std::vector<MarkerGapReport> markers;  // those with a gap
    std::vector<std::string> warnings, inputs;
};
GapFillToolRun runGapFillTool(const GapFillToolOptions& options);
// The filled TRC at `out` ("": <trial>_filled.trc beside the input).
std::vector<std::string> writeGapFillOutputs(const GapFillToolRun& run, const GapFillToolOptions& options, const std::string& out);

}  // namespace rtmsk
