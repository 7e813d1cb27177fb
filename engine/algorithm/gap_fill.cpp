#include "algorithm/gap_fill.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "common/check.hpp"
#include "common/error.hpp"

namespace rtmsk {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Visible markers closer than this to one line (m) do not fix a rotation about it.
constexpr double kCollinearM = 1e-3;
// A cluster whose markers fit their reference this well (RMS, m) moves as one body and may lend a neighbour its joint centre.
constexpr double kRigidResidualM = 3e-3;
// The farthest a joint centre may lie from the markers of the cluster that lends it (m).
constexpr double kLendingReachM = 0.3;
// The model's joint centre counts as this many frames' worth of evidence for the learnt one (m^2 per frame: unit rotations).
constexpr double kModelCentreWeight = 1.0;
// Complete frames of both clusters a joint centre is learnt from, after which it stands.
constexpr int kLinkFrames = 1000;

// The rigid motion (R, t) that carries the columns of `from` onto those of
// `to` in the least-squares sense (Kabsch). H = sum (a_i - a)(b_i - b)^T =
// U S V^T gives R = V U^T (a reflection turned into a rotation); V and S come
// from the closed-form eigensolution of H^T H (3 x 3, no iteration: a tenth
// of an SVD's time), U's first two columns from H V / S, its third (and V's)
// as the cross product of the first two, which makes R a proper rotation.
// spread: the singular values of `from`'s centred columns, largest first
// (how far from a point, a line, a plane they are).
void fitRigidMotion(const Eigen::Ref<const Eigen::Matrix3Xd>& from, const Eigen::Ref<const Eigen::Matrix3Xd>& to, Eigen::Matrix3d& R,
                    Eigen::Vector3d& t, Eigen::Vector3d* spread = nullptr) {
    const Eigen::Vector3d a = from.rowwise().mean(), b = to.rowwise().mean();
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero(), S = Eigen::Matrix3d::Zero();
    for (Eigen::Index i = 0; i < from.cols(); ++i) {
        const Eigen::Vector3d p = from.col(i) - a;
        H += p * (to.col(i) - b).transpose();
        if (spread) S += p * p.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
    eigen.computeDirect(H.transpose() * H);  // ascending eigenvalues
    const Eigen::Vector3d v1 = eigen.eigenvectors().col(2), v2 = eigen.eigenvectors().col(1);
    const double s1 = std::sqrt(std::max(eigen.eigenvalues()[2], 0.0)), s2 = std::sqrt(std::max(eigen.eigenvalues()[1], 0.0));
    if (!(s2 > 1e-12 * std::max(s1, 1e-300))) {  // the points on a line (or one point): no rotation fixed; callers check the spread
        R.setIdentity();
        t = b - a;
    } else {
        const Eigen::Vector3d u1 = (H * v1 / s1).normalized(), u2 = (H * v2 / s2 - (H * v2 / s2).dot(u1) * u1).normalized();
        Eigen::Matrix3d V, U;
        V << v1, v2, v1.cross(v2);
        U << u1, u2, u1.cross(u2);
        R = V * U.transpose();
        t = b - R * a;
    }
    if (spread) {
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> scatter;
        scatter.computeDirect(S, Eigen::EigenvaluesOnly);
        const Eigen::Vector3d e = scatter.eigenvalues().cwiseMax(0.0).cwiseSqrt();
        *spread = Eigen::Vector3d(e[2], e[1], e[0]);
    }
}

// The least rotation that turns direction u onto direction v (both non-zero).
Eigen::Matrix3d calcSwing(const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
    return Eigen::Quaterniond::FromTwoVectors(u, v).toRotationMatrix();
}

}  // namespace

bool isMarkerMissing(const Eigen::Vector3d& p) { return !p.allFinite() || (p.x() == 0 && p.y() == 0 && p.z() == 0); }

GapFillProblem::GapFillProblem(std::vector<std::vector<int>> clusters, int numMarkers, GapFillSettings settings, std::vector<ClusterGeometry> geometry,
                               std::vector<ClusterLink> links)
    : clusters_(std::move(clusters)), numMarkers_(numMarkers), settings_(settings), geometry_(std::move(geometry)), links_(std::move(links)) {
    if (settings_.minVisible < 1 || settings_.minVisible > 3) throw Error("gap filling: the markers needed to fill must be 1, 2 or 3");
    if (!(settings_.maxGapS >= 0)) throw Error("gap filling: the longest gap must be 0 s or more");
    if (!(settings_.jumpM > 0)) throw Error("gap filling: the jump threshold must be positive");
    if (settings_.referenceFrames < 1) throw Error("gap filling: a reference needs at least one complete frame");
    if (!(settings_.maxResidualM > 0)) throw Error("gap filling: the largest residual of a cluster's fit must be positive");
    std::vector<char> used(static_cast<std::size_t>(numMarkers), 0);
    for (const auto& c : clusters_)
        for (int m : c) {
            if (m < 0 || m >= numMarkers) throw Error("gap filling: a cluster names marker " + std::to_string(m) + " of " + std::to_string(numMarkers));
            if (used[static_cast<std::size_t>(m)]++) throw Error("gap filling: marker " + std::to_string(m) + " is in two clusters");
        }
    if (!links_.empty() && geometry_.size() != clusters_.size()) throw Error("gap filling: joints between clusters need every cluster's model geometry");
    for (std::size_t k = 0; k < geometry_.size(); ++k)
        if (geometry_[k].modelLocations.cols() != static_cast<Eigen::Index>(clusters_[k].size()))
            throw Error("gap filling: cluster " + std::to_string(k) + "'s model geometry has another number of markers");
    for (const ClusterLink& l : links_)
        if (l.first < 0 || l.second < 0 || l.first >= static_cast<int>(clusters_.size()) || l.second >= static_cast<int>(clusters_.size()) ||
            l.first == l.second)
            throw Error("gap filling: a joint links clusters " + std::to_string(l.first) + " and " + std::to_string(l.second));
}

GapFillData::GapFillData(const GapFillProblem& problem)
    : lastSeen_(static_cast<std::size_t>(problem.getNumMarkers()), -std::numeric_limits<double>::infinity()),
      usable_(static_cast<std::size_t>(problem.getNumMarkers()), 0),
      filledPerMarker_(static_cast<std::size_t>(problem.getNumMarkers()), 0),
      fillsBySource_(static_cast<std::size_t>(problem.getNumMarkers()), std::array<std::uint64_t, kNumFillSources>{}) {
    std::size_t largest = 0;
    for (const auto& c : problem.getClusters()) {
        Cluster k;
        k.reference = Eigen::Matrix3Xd::Zero(3, static_cast<Eigen::Index>(c.size()));
        clusters_.push_back(k);
        largest = std::max(largest, c.size());
    }
    links_.resize(problem.getLinks().size());
    // Scratch: a cluster's reference points and its frame's, side by side, with room for its joints' centres.
    std::vector<int> links(problem.getClusters().size(), 0);
    for (const ClusterLink& l : problem.getLinks()) ++links[static_cast<std::size_t>(l.first)], ++links[static_cast<std::size_t>(l.second)];
    const int mostLinks = links.empty() ? 0 : *std::max_element(links.begin(), links.end());
    aligned_ = Eigen::Matrix3Xd::Zero(3, static_cast<Eigen::Index>(2 * (largest + static_cast<std::size_t>(mostLinks))));
}

void fillMarkerGaps(const GapFillProblem& problem, GapFillData& data, double time, Eigen::Ref<Eigen::Matrix3Xd> markers, MarkerFill* status) {
    checkSize("fillMarkerGaps", "markers", markers.cols(), problem.getNumMarkers());
    const GapFillSettings& s = problem.getSettings();
    const int nm = problem.getNumMarkers();
    for (int m = 0; m < nm; ++m) {
        const bool seen = !isMarkerMissing(markers.col(m));
        data.usable_[static_cast<std::size_t>(m)] = seen;
        if (!seen) markers.col(m).setConstant(kNaN);  // (0, 0, 0) is missing, as NaN is, for every stage after this one
        if (status) status[m] = seen ? MarkerFill::Observed : MarkerFill::Missing;
    }
    const auto& clusters = problem.getClusters();
    const Eigen::Index capacity = data.aligned_.cols() / 2;
    auto refPoints = data.aligned_.leftCols(capacity);         // points of the reference...
    auto seenPoints = data.aligned_.middleCols(capacity, capacity);  // ...and where they are this frame
    // The cluster's seen markers into the scratch; returns how many.
    const auto gather = [&](std::size_t k) {
        const std::vector<int>& members = clusters[k];
        const GapFillData::Cluster& cluster = data.clusters_[k];
        Eigen::Index v = 0;
        for (std::size_t i = 0; i < members.size(); ++i)
            if (data.usable_[static_cast<std::size_t>(members[i])]) {
                refPoints.col(v) = cluster.reference.col(static_cast<Eigen::Index>(i));
                seenPoints.col(v) = markers.col(members[i]);
                ++v;
            }
        return v;
    };
    // Where the model puts a point of cluster k's body frame, in its reference (the reference as it is now).
    const auto inReference = [&](std::size_t k, const Eigen::Vector3d& inBody) {
        GapFillData::Cluster& c = data.clusters_[k];
        if (c.modelStale) fitRigidMotion(problem.getGeometry()[k].modelLocations, c.reference, c.modelR, c.modelT), c.modelStale = false;
        return Eigen::Vector3d(c.modelR * inBody + c.modelT);
    };
    // Link l's centre in both clusters' references: the frames' least-squares point, drawn towards the model's.
    const auto calcCentres = [&](std::size_t l) {
        GapFillData::LinkFit& fit = data.links_[l];
        const ClusterLink& link = problem.getLinks()[l];
        if (!fit.stale && !data.clusters_[static_cast<std::size_t>(link.first)].modelStale && !data.clusters_[static_cast<std::size_t>(link.second)].modelStale)
            return fit.centres;
        Eigen::Matrix<double, 6, 1> prior;
        prior << inReference(static_cast<std::size_t>(link.first), link.inFirst), inReference(static_cast<std::size_t>(link.second), link.inSecond);
        const Eigen::Matrix<double, 6, 6> A = fit.AtA + kModelCentreWeight * Eigen::Matrix<double, 6, 6>::Identity();
        fit.centres = A.ldlt().solve(fit.Atb + kModelCentreWeight * prior);
        fit.stale = false;
        return fit.centres;
    };

    // A cluster's fit from its own seen markers (3 or more): a jump rejected,
    // the pose, in the calibration window the shape learnt (from complete
    // frames only, never from a fill).
    const auto fitCluster = [&](std::size_t k) {
        const std::vector<int>& members = clusters[k];
        GapFillData::Cluster& cluster = data.clusters_[k];
        cluster.pending = false;
        const auto n = static_cast<Eigen::Index>(members.size());
        Eigen::Index visible = gather(k);
        Eigen::Vector3d spread;
        fitRigidMotion(refPoints.leftCols(visible), seenPoints.leftCols(visible), cluster.R, cluster.t, &spread);
        if (visible >= 4) {  // a jump: the marker the others place farthest, if beyond jumpM
            double worst = 0;
            int worstMarker = -1;
            for (Eigen::Index i = 0; i < n; ++i) {
                const int m = members[static_cast<std::size_t>(i)];
                if (!data.usable_[static_cast<std::size_t>(m)]) continue;
                const double r = (cluster.R * cluster.reference.col(i) + cluster.t - markers.col(m)).norm();
                if (r > worst) worst = r, worstMarker = m;
            }
            if (worst > s.jumpM) {
                data.usable_[static_cast<std::size_t>(worstMarker)] = 0;
                markers.col(worstMarker).setConstant(kNaN);
                if (status) status[worstMarker] = MarkerFill::Missing;
                ++data.counts_.jumps;
                visible = gather(k);
                cluster.visible = static_cast<int>(visible);
                fitRigidMotion(refPoints.leftCols(visible), seenPoints.leftCols(visible), cluster.R, cluster.t, &spread);
            }
        }
        if (!(spread[1] > kCollinearM)) {
            ++data.counts_.degenerate;
            return;
        }
        if (visible == n && cluster.referenceCount < s.referenceFrames) {
            const double weight = 1.0 / (cluster.referenceCount + 1);
            for (Eigen::Index i = 0; i < n; ++i)
                cluster.reference.col(i) += weight * (cluster.R.transpose() * (seenPoints.col(i) - cluster.t) - cluster.reference.col(i));
            cluster.modelStale = true;
            fitRigidMotion(cluster.reference, seenPoints.leftCols(n), cluster.R, cluster.t);
            gather(k);
        }
        double squares = 0;  // a loop, not an expression: Eigen's would make a temporary on the heap
        for (Eigen::Index i = 0; i < visible; ++i) squares += (cluster.R * refPoints.col(i) + cluster.t - seenPoints.col(i)).squaredNorm();
        cluster.residual = std::sqrt(squares / static_cast<double>(visible));
        cluster.lastRotation = cluster.R;
        cluster.hasLast = true;
        cluster.placed = true;
    };
    // Whether a cluster's joint centres still learn (SCoRE), which needs its pose in every complete frame.
    const auto stillLearning = [&](std::size_t k) {
        for (std::size_t l = 0; l < problem.getLinks().size(); ++l)
            if ((problem.getLinks()[l].first == static_cast<int>(k) || problem.getLinks()[l].second == static_cast<int>(k)) &&
                data.links_[l].frames < kLinkFrames)
                return true;
        return false;
    };

    // 1. Each cluster on its own. One complete after its calibration is fitted
    // only if a neighbour asks for its joint (pending): a frame with no gap
    // then costs no fit at all.
    for (std::size_t k = 0; k < clusters.size(); ++k) {
        GapFillData::Cluster& cluster = data.clusters_[k];
        cluster.placed = cluster.pending = false;
        const auto n = static_cast<Eigen::Index>(clusters[k].size());
        const Eigen::Index visible = gather(k);
        cluster.visible = static_cast<int>(visible);
        if (cluster.referenceCount == 0) {
            if (visible == n && n >= 2) {  // the first complete frame: the reference, at this pose
                cluster.reference = seenPoints.leftCols(n);
                cluster.modelStale = true;
                ++cluster.referenceCount;
                cluster.R.setIdentity(), cluster.t.setZero(), cluster.residual = 0;
                cluster.lastRotation = cluster.R, cluster.hasLast = true, cluster.placed = true;
            }
            continue;
        }
        if (visible < 3) continue;
        const bool complete = visible == n;
        if (complete && cluster.referenceCount >= s.referenceFrames && s.minVisible >= 3 && !stillLearning(k)) cluster.pending = true;
        else fitCluster(k);
        if (complete) ++cluster.referenceCount;
    }
    // The links' centres learn from the frames in which both clusters were seen complete.
    for (std::size_t l = 0; l < problem.getLinks().size(); ++l) {
        const ClusterLink& link = problem.getLinks()[l];
        const GapFillData::Cluster &a = data.clusters_[static_cast<std::size_t>(link.first)], &b = data.clusters_[static_cast<std::size_t>(link.second)];
        const auto complete = [&](const GapFillData::Cluster& c, int k) {
            return c.placed && c.referenceCount > 1 && c.visible == static_cast<int>(clusters[static_cast<std::size_t>(k)].size());
        };
        if (data.links_[l].frames >= kLinkFrames || !complete(a, link.first) || !complete(b, link.second)) continue;
        // R_a c_a + t_a = R_b c_b + t_b: [R_a  -R_b] [c_a; c_b] = t_b - t_a.
        Eigen::Matrix<double, 3, 6> J;
        J << a.R, -b.R;
        data.links_[l].AtA += J.transpose() * J;
        data.links_[l].Atb += J.transpose() * (b.t - a.t);
        ++data.links_[l].frames;
        data.links_[l].stale = true;
    }
    // 2. Clusters with two seen markers, outwards from those placed by their
    // own markers: a joint shared with a placed neighbour adds its centre as a
    // third point. A neighbour placed by its own markers lends it only if they
    // moved as one body (a small residual); one placed so in turn lends it on
    // the next pass, so each pass reaches one joint farther.
    for (bool progress = !problem.getLinks().empty(); progress;) {
        progress = false;
        for (std::size_t k = 0; k < clusters.size(); ++k) {
            GapFillData::Cluster& cluster = data.clusters_[k];
            if (cluster.placed || cluster.referenceCount == 0 || cluster.visible != 2) continue;
            // Neighbours fitted on demand first: a fit gathers into the same scratch this cluster's points go to.
            for (const ClusterLink& l : problem.getLinks())
                if (const int other = l.first == static_cast<int>(k) ? l.second : l.second == static_cast<int>(k) ? l.first : -1;
                    other >= 0 && data.clusters_[static_cast<std::size_t>(other)].pending)
                    fitCluster(static_cast<std::size_t>(other));
            Eigen::Index v = gather(k);
            for (std::size_t li = 0; li < problem.getLinks().size(); ++li) {
                const ClusterLink& l = problem.getLinks()[li];
                const bool first = l.first == static_cast<int>(k);
                if (!first && l.second != static_cast<int>(k)) continue;
                const auto other = static_cast<std::size_t>(first ? l.second : l.first);
                const GapFillData::Cluster& neighbour = data.clusters_[other];
                if (!neighbour.placed || neighbour.placedThisPass || (neighbour.visible >= 3 && neighbour.residual > kRigidResidualM)) continue;
                // A centre far from the neighbour's markers carries its rotation's error times that distance (the lumbar joint from the
                // shoulders' and head's markers, half a metre): it is not lent.
                const Eigen::Vector3d& lent = first ? l.inSecond : l.inFirst;
                if ((lent - problem.getGeometry()[other].modelLocations.rowwise().mean()).norm() > kLendingReachM) continue;
                const Eigen::Matrix<double, 6, 1> centres = calcCentres(li);
                refPoints.col(v) = first ? centres.head<3>() : centres.tail<3>();
                seenPoints.col(v) = neighbour.R * (first ? centres.tail<3>() : centres.head<3>()) + neighbour.t;
                ++v;
            }
            if (v < 3) continue;
            Eigen::Vector3d spread;
            fitRigidMotion(refPoints.leftCols(v), seenPoints.leftCols(v), cluster.R, cluster.t, &spread);
            if (spread[1] <= kCollinearM) continue;
            cluster.placed = cluster.placedThisPass = true;
            cluster.visible = -1;  // placed with joints' help
            progress = true;
        }
        for (auto& c : data.clusters_) c.placedThisPass = false;
    }
    // 3. Fill every missing member of a placed cluster, or by the fallbacks.
    for (std::size_t k = 0; k < clusters.size(); ++k) {
        const std::vector<int>& members = clusters[k];
        GapFillData::Cluster& cluster = data.clusters_[k];
        const auto n = static_cast<Eigen::Index>(members.size());
        if (cluster.visible == n) continue;  // nothing missing
        FillSource source = cluster.visible == -1 ? FillSource::WithJoints : FillSource::Markers;
        bool placed = cluster.placed && !(cluster.visible >= 3 && cluster.residual > s.maxResidualM);
        Eigen::Matrix3d R = cluster.R;
        Eigen::Vector3d t = cluster.t;
        if (!placed && cluster.referenceCount > 0 && cluster.hasLast) {
            const Eigen::Index v = gather(k);
            if (v == 2 && s.minVisible <= 2) {
                const Eigen::Vector3d before = cluster.lastRotation * (refPoints.col(1) - refPoints.col(0)), now = seenPoints.col(1) - seenPoints.col(0);
                if (before.norm() > kCollinearM && now.norm() > kCollinearM) {
                    R = calcSwing(before, now) * cluster.lastRotation;
                    t = seenPoints.col(0) - R * refPoints.col(0);
                    placed = true, source = FillSource::Swing;
                }
            } else if (v == 1 && s.minVisible <= 1) {
                R = cluster.lastRotation;
                t = seenPoints.col(0) - R * refPoints.col(0);
                placed = true, source = FillSource::OneMarker;
            }
        }
        for (Eigen::Index i = 0; i < n; ++i) {
            const int m = members[static_cast<std::size_t>(i)];
            if (data.usable_[static_cast<std::size_t>(m)]) continue;
            if (!placed || time - data.lastSeen_[static_cast<std::size_t>(m)] > s.maxGapS) {
                ++data.counts_.unfilled;
                continue;
            }
            const Eigen::Vector3d placedAt = R * cluster.reference.col(i) + t;
            if (!placedAt.allFinite()) {  // never a made-up value: a degenerate fit leaves the marker missing
                ++data.counts_.degenerate, ++data.counts_.unfilled;
                continue;
            }
            markers.col(m) = placedAt;
            if (status) status[m] = MarkerFill::Filled;
            ++data.counts_.filled;
            ++data.filledPerMarker_[static_cast<std::size_t>(m)];
            ++data.fillsBySource_[static_cast<std::size_t>(m)][static_cast<std::size_t>(source)];
        }
    }
    for (int m = 0; m < nm; ++m)
        if (data.usable_[static_cast<std::size_t>(m)]) data.lastSeen_[static_cast<std::size_t>(m)] = time;
}

}  // namespace rtmsk
