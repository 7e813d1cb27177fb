#pragma once
// A whole trial's marker gaps, filled three ways, for the offline tool
// (`rtmsk fill`) and the validation that compares them:
//   cluster  the live pipeline's rigid-cluster fill (algorithm/gap_fill.hpp),
//            run over the frames in order, so offline fills what live fills;
//   lowrank  iterative low-rank reconstruction over the whole trial (PCA, as
//            Federolf 2013 and Gløersen & Federolf 2016 use the markers'
//            intercorrelations): the gaps start as linear interpolations,
//            then are replaced by their projection on the principal
//            components holding 99.5 % of the variance, until they move less
//            than 0.01 mm. Dense (Eigen's divide-and-conquer SVD of the
//            frames x 3 markers matrix): the problem has no sparsity to use;
//   spline   a natural cubic spline through each marker's samples (OpenSim's
//            GCVSpline without smoothing), for short gaps.
// Each leaves a gap longer than maxGapS (from the last sample before it to
// the first after it), or at either end of the trial (spline, lowrank:
// nothing to interpolate towards), missing (NaN).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "algorithm/gap_fill.hpp"
#include "io/trc_io.hpp"
#include "multibody/model.hpp"

namespace rtmsk {

enum class GapFillMethod { Cluster, LowRank, Spline };
// "cluster", "lowrank", "spline"; throws naming the choices.
GapFillMethod parseGapFillMethod(const std::string& name);
const char* toString(GapFillMethod method);

struct TrialGapFill {
    MarkerTrajectories filled;
    // frames x markers: what became of each marker in each frame.
    std::vector<std::vector<MarkerFill>> status;
    GapFillCounts counts;                       // cluster only: the filler's own counts
    std::vector<std::array<std::uint64_t, kNumFillSources>> fillsBySource;  // cluster only: per marker, its fills by FillSource
};

// model: the trial's markers' bodies (cluster only; may be null otherwise).
TrialGapFill fillTrialGaps(const MarkerTrajectories& markers, GapFillMethod method, const GapFillSettings& settings, const Model* model);

// Per marker: its gaps (runs of missing frames), as frame ranges [first, last].
std::vector<std::vector<std::pair<int, int>>> findMarkerGaps(const MarkerTrajectories& markers);

}  // namespace rtmsk
