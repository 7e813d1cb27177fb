#pragma once
// Marker gaps filled from rigid clusters, frame by frame, causally (so the
// live pipeline and the offline tool fill the same frames the same way).
//
// A cluster is the markers fixed to one body. Its reference shape is learnt
// only from frames in which every marker of the cluster was really seen
// (never from a filled value): the first such frame, then the running mean
// of the later ones, each aligned to it (Procrustes), over the first
// `referenceFrames` such frames (a calibration window), after which it
// stands. A marker missing from a frame (NaN, or exactly (0, 0, 0), as some
// systems send an occluded marker) is placed by the least-squares rigid
// motion (Kabsch's SVD) that carries the reference's visible markers onto the
// frame's. A cluster with only two markers seen borrows a third point from
// its neighbours: the centre of a joint it shares with a body whose cluster
// is placed this frame (from three seen markers, or so in turn); bodies are
// placed in that order, outwards from those seen best. Where that centre lies
// relative to each cluster is learnt as the point that moves least between
// the two (SCoRE, Ehrig et al. 2006) over the frames in which both were seen
// complete, drawn towards where the model puts it (which decides alone
// before such frames, and along a hinge's axis, which motion cannot). With fewer visible markers
// than `minVisible`, or no reference yet, or the points (nearly) collinear,
// it stays missing; a `minVisible` of 2 or 1 allows the stated fallbacks
// when no joint helps: with 2, the last full fit's rotation swung by the
// least rotation that turns the pair's direction onto today's; with 1, that
// rotation moved with the one marker. A marker missing longer than `maxGapS` (since it was last
// really seen) stays missing. A visible marker that lies farther than
// `jumpM` from where the others put it (with at least 4 visible) is rejected
// as a jump: not used to place the others, and filled itself.
//
// Model/Data as elsewhere: GapFillProblem is immutable and shared,
// GapFillData one stream's state; fillMarkerGaps allocates nothing.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace rtmsk {

struct GapFillSettings {
    int minVisible = 3;        // markers of a cluster that must be seen to fill the others (3: a full rigid fit; 2, 1: the fallbacks)
    double maxGapS = 0.5;      // the longest gap filled, s (since the marker was last seen)
    double jumpM = 0.05;       // a visible marker this far from the others' fit is a jump, m
    int referenceFrames = 100;  // complete frames averaged into a cluster's reference shape, which then stands
    double maxResidualM = 0.005;  // a cluster whose seen markers fit its reference worse than this (RMS) moves as no one body: it fills nothing
};

// What became of a marker in a frame.
enum class MarkerFill : std::uint8_t { Observed = 0, Filled = 1, Missing = 2 };

// Two clusters' bodies joined by a joint, and where its centre lies in each
// body's frame; with each cluster's markers where the model puts them in its
// body's frame (ClusterGeometry), the centre is found relative to the markers.
struct ClusterLink {
    int first = -1, second = -1;                // cluster indices
    Eigen::Vector3d inFirst, inSecond;          // the joint centre in each body's frame (m)
};
struct ClusterGeometry {
    Eigen::Matrix3Xd modelLocations;  // per member marker, where the model puts it in the body's frame (m)
};

class GapFillProblem {
public:
    // clusters: per body, the indices of its markers in the frame's marker
    // array (each marker in one cluster at most; a cluster of one marker
    // cannot be filled). numMarkers: the frame's markers. geometry and links
    // (both or neither): the model's markers per cluster and the joints
    // between the clusters' bodies.
    GapFillProblem(std::vector<std::vector<int>> clusters, int numMarkers, GapFillSettings settings,
                   std::vector<ClusterGeometry> geometry = {}, std::vector<ClusterLink> links = {});
    const std::vector<std::vector<int>>& getClusters() const { return clusters_; }
    const std::vector<ClusterGeometry>& getGeometry() const { return geometry_; }
    const std::vector<ClusterLink>& getLinks() const { return links_; }
    int getNumMarkers() const { return numMarkers_; }
    const GapFillSettings& getSettings() const { return settings_; }

private:
    std::vector<std::vector<int>> clusters_;
    int numMarkers_;
    GapFillSettings settings_;
    std::vector<ClusterGeometry> geometry_;
    std::vector<ClusterLink> links_;
};

// How a fill was placed, for the counts: from 3 or more seen markers, from 2
// and the joint centres of placed neighbours, from 2 alone (the swing), or 1.
enum class FillSource : std::uint8_t { Markers = 0, WithJoints = 1, Swing = 2, OneMarker = 3 };
inline constexpr int kNumFillSources = 4;

struct GapFillCounts {
    std::uint64_t filled = 0;     // marker-frames filled
    std::uint64_t unfilled = 0;   // marker-frames left missing (too few visible, no reference, too long a gap, degenerate)
    std::uint64_t jumps = 0;      // visible markers rejected as jumps (and filled)
    std::uint64_t degenerate = 0;  // fills refused because the visible markers were collinear
};

class GapFillData {
public:
    explicit GapFillData(const GapFillProblem& problem);
    const GapFillCounts& getCounts() const { return counts_; }
    // Per marker: marker-frames filled so far.
    const std::vector<std::uint64_t>& getFilledPerMarker() const { return filledPerMarker_; }
    // Per marker: how many of its fills came from each FillSource.
    const std::vector<std::array<std::uint64_t, kNumFillSources>>& getFillsBySource() const { return fillsBySource_; }
    // Whether cluster k has a reference shape yet.
    bool hasReference(std::size_t k) const { return clusters_[k].referenceCount > 0; }

private:
    friend void fillMarkerGaps(const GapFillProblem&, GapFillData&, double, Eigen::Ref<Eigen::Matrix3Xd>, MarkerFill*);
    struct Cluster {
        Eigen::Matrix3Xd reference;  // the shape, one column per marker of the cluster
        int referenceCount = 0;      // complete frames averaged into it
        // The model's body frame in the reference (the model's markers fitted to it), kept while the reference stands.
        Eigen::Matrix3d modelR = Eigen::Matrix3d::Identity();
        Eigen::Vector3d modelT = Eigen::Vector3d::Zero();
        bool modelStale = true;
        Eigen::Matrix3d lastRotation = Eigen::Matrix3d::Identity();  // reference -> ground, the last frame fitted
        bool hasLast = false;
        // This frame: placed (pose reference -> ground), and how.
        bool placed = false, placedThisPass = false;
        bool pending = false;  // complete and calibrated: fitted only when a neighbour asks
        Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
        Eigen::Vector3d t = Eigen::Vector3d::Zero();
        int visible = 0;
        double residual = 0;  // RMS of the fit over the seen markers (m): how rigid the cluster is this frame
    };
    std::vector<Cluster> clusters_;
    // Per link: the normal equations of its centre in both clusters' references (SCoRE, Ehrig et al. 2006),
    // from the frames in which both clusters were seen complete.
    struct LinkFit {
        Eigen::Matrix<double, 6, 6> AtA = Eigen::Matrix<double, 6, 6>::Zero();
        Eigen::Matrix<double, 6, 1> Atb = Eigen::Matrix<double, 6, 1>::Zero();
        int frames = 0;                                     // complete frames of both clusters taken in (at most kLinkFrames)
        Eigen::Matrix<double, 6, 1> centres = Eigen::Matrix<double, 6, 1>::Zero();  // the solution, kept until the fit or a reference changes
        bool stale = true;
    };
    std::vector<LinkFit> links_;
    std::vector<double> lastSeen_;  // per marker: the time it was last really seen (-inf: never)
    std::vector<char> usable_;      // scratch, per marker: seen this frame and not a jump
    Eigen::Matrix3Xd aligned_;      // scratch: a complete frame in the reference's pose
    GapFillCounts counts_;
    std::vector<std::uint64_t> filledPerMarker_;
    std::vector<std::array<std::uint64_t, kNumFillSources>> fillsBySource_;
};

// A marker column that counts as missing: NaN anywhere, or exactly (0, 0, 0).
bool isMarkerMissing(const Eigen::Vector3d& p);

// [rt] One frame at `time` (s, increasing): fills markers (3 x numMarkers,
// metres) in place; status (numMarkers, may be null) says what became of each.
void fillMarkerGaps(const GapFillProblem& problem, GapFillData& data, double time, Eigen::Ref<Eigen::Matrix3Xd> markers, MarkerFill* status);

}  // namespace rtmsk
