#include "trial/marker_gaps.hpp"

#include <Eigen/SVD>
#include <cmath>
#include <limits>

#include "common/error.hpp"
#include "signal/natural_spline.hpp"
#include "trial/marker_clusters.hpp"

namespace rtmsk {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool isMissing(const MarkerTrajectories& t, int frame, int marker) {
    return isMarkerMissing(t.xyz.block<1, 3>(frame, 3 * marker).transpose());
}

// A gap is filled by interpolation when it has samples on both sides, spanning at most maxGapS between them.
bool isInterpolable(const MarkerTrajectories& t, const std::pair<int, int>& gap, double maxGapS) {
    if (gap.first == 0 || gap.second + 1 >= t.getNumFrames()) return false;
    return t.time[gap.second + 1] - t.time[gap.first - 1] <= maxGapS;
}

TrialGapFill fillByCluster(const MarkerTrajectories& markers, const GapFillSettings& settings, const Model& model) {
    const MarkerClusters bound = bindMarkerClusters(model, markers.names);
    const GapFillProblem problem = makeGapFillProblem(bound, static_cast<int>(markers.names.size()), settings);
    GapFillData data(problem);
    TrialGapFill out;
    out.filled = markers;
    const int nm = static_cast<int>(markers.names.size());
    Eigen::Matrix3Xd frame(3, nm);
    std::vector<MarkerFill> status(static_cast<std::size_t>(nm));
    for (int f = 0; f < markers.getNumFrames(); ++f) {
        for (int m = 0; m < nm; ++m) frame.col(m) = markers.xyz.block<1, 3>(f, 3 * m).transpose();
        fillMarkerGaps(problem, data, markers.time[f], frame, status.data());
        for (int m = 0; m < nm; ++m) out.filled.xyz.block<1, 3>(f, 3 * m) = frame.col(m).transpose();
        out.status.push_back(status);
    }
    out.counts = data.getCounts();
    out.fillsBySource = data.getFillsBySource();
    return out;
}

TrialGapFill fillBySpline(const MarkerTrajectories& markers, const GapFillSettings& settings) {
    TrialGapFill out;
    out.filled = markers;
    const int nf = markers.getNumFrames(), nm = static_cast<int>(markers.names.size());
    out.status.assign(static_cast<std::size_t>(nf), std::vector<MarkerFill>(static_cast<std::size_t>(nm), MarkerFill::Observed));
    const auto gaps = findMarkerGaps(markers);
    for (int m = 0; m < nm; ++m) {
        const auto& mine = gaps[static_cast<std::size_t>(m)];
        for (const auto& g : mine)
            for (int f = g.first; f <= g.second; ++f) {
                out.status[static_cast<std::size_t>(f)][static_cast<std::size_t>(m)] = MarkerFill::Missing;
                out.filled.xyz.block<1, 3>(f, 3 * m).setConstant(kNaN);
            }
        if (mine.empty()) continue;
        std::vector<int> seen;
        for (int f = 0; f < nf; ++f)
            if (!isMissing(markers, f, m)) seen.push_back(f);
        if (seen.size() < 4) continue;  // too few samples for a cubic
        Eigen::VectorXd x(static_cast<Eigen::Index>(seen.size()));
        Eigen::MatrixXd y(static_cast<Eigen::Index>(seen.size()), 3);
        for (std::size_t k = 0; k < seen.size(); ++k) {
            x[static_cast<Eigen::Index>(k)] = markers.time[seen[k]];
            y.row(static_cast<Eigen::Index>(k)) = markers.xyz.block<1, 3>(seen[k], 3 * m);
        }
        const NaturalSpline spline(3, x, y);
        Eigen::Vector3d p;
        for (const auto& g : mine) {
            if (!isInterpolable(markers, g, settings.maxGapS)) continue;
            for (int f = g.first; f <= g.second; ++f) {
                spline.calcAll(0, markers.time[f], p);
                out.filled.xyz.block<1, 3>(f, 3 * m) = p.transpose();
                out.status[static_cast<std::size_t>(f)][static_cast<std::size_t>(m)] = MarkerFill::Filled;
            }
        }
    }
    return out;
}

TrialGapFill fillByLowRank(const MarkerTrajectories& markers, const GapFillSettings& settings) {
    const int nf = markers.getNumFrames(), nm = static_cast<int>(markers.names.size());
    TrialGapFill out;
    out.filled = markers;
    out.status.assign(static_cast<std::size_t>(nf), std::vector<MarkerFill>(static_cast<std::size_t>(nm), MarkerFill::Observed));
    const auto gaps = findMarkerGaps(markers);
    // The markers seen at least twice take part; the gaps to fill are the interpolable ones.
    std::vector<int> columns;
    for (int m = 0; m < nm; ++m) {
        int seen = 0;
        for (int f = 0; f < nf; ++f) seen += isMissing(markers, f, m) ? 0 : 1;
        if (seen >= 2) columns.push_back(m);
    }
    const auto nc = static_cast<Eigen::Index>(3 * columns.size());
    Eigen::MatrixXd X(nf, nc);
    Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic> missing(nf, nc);
    for (std::size_t k = 0; k < columns.size(); ++k) {
        const int m = columns[k];
        // Start: linear interpolation between the samples either side (held at the ends).
        int before = -1;
        for (int f = 0; f < nf; ++f) {
            const bool gone = isMissing(markers, f, m);
            missing.block<1, 3>(f, static_cast<Eigen::Index>(3 * k)).setConstant(gone);
            const auto relative = [&](int row) { return Eigen::RowVector3d(markers.xyz.block<1, 3>(row, 3 * m)); };
            if (!gone) {
                X.block<1, 3>(f, static_cast<Eigen::Index>(3 * k)) = relative(f);
                before = f;
                continue;
            }
            int after = f;
            while (after < nf && isMissing(markers, after, m)) ++after;
            for (int g = f; g < after; ++g) {
                const Eigen::RowVector3d a = before >= 0 ? relative(before) : relative(after);
                const Eigen::RowVector3d b = after < nf ? relative(after) : a;
                const double w = before >= 0 && after < nf ? (markers.time[g] - markers.time[before]) / (markers.time[after] - markers.time[before]) : 0.0;
                X.block<1, 3>(g, static_cast<Eigen::Index>(3 * k)) = (1 - w) * a + w * b;
            }
            f = after - 1;
        }
    }
    if (missing.any() && nf > 2) {
        for (int iteration = 0; iteration < 200; ++iteration) {
            const Eigen::RowVectorXd mean = X.colwise().mean();
            const Eigen::MatrixXd centred = X.rowwise() - mean;
            const Eigen::BDCSVD<Eigen::MatrixXd> svd(centred, Eigen::ComputeThinU | Eigen::ComputeThinV);
            const Eigen::VectorXd energy = svd.singularValues().array().square();
            const double total = energy.sum();
            Eigen::Index rank = 0;
            for (double kept = 0; rank < energy.size() && kept < 0.995 * total; ++rank) kept += energy[rank];
            rank = std::max<Eigen::Index>(1, std::min(rank, energy.size() - 1));
            const Eigen::MatrixXd low = (svd.matrixU().leftCols(rank) * svd.singularValues().head(rank).asDiagonal() *
                                         svd.matrixV().leftCols(rank).transpose()).rowwise() + mean;
            double moved = 0;
            for (Eigen::Index r = 0; r < nf; ++r)
                for (Eigen::Index c = 0; c < nc; ++c)
                    if (missing(r, c)) {
                        moved = std::max(moved, std::abs(low(r, c) - X(r, c)));
                        X(r, c) = low(r, c);
                    }
            if (moved < 1e-5) break;
        }
    }
    for (int m = 0; m < nm; ++m)
        for (const auto& g : gaps[static_cast<std::size_t>(m)])
            for (int f = g.first; f <= g.second; ++f) {
                out.status[static_cast<std::size_t>(f)][static_cast<std::size_t>(m)] = MarkerFill::Missing;
                out.filled.xyz.block<1, 3>(f, 3 * m).setConstant(kNaN);
            }
    for (std::size_t k = 0; k < columns.size(); ++k) {
        const int m = columns[k];
        for (const auto& g : gaps[static_cast<std::size_t>(m)]) {
            if (!isInterpolable(markers, g, settings.maxGapS)) continue;
            for (int f = g.first; f <= g.second; ++f) {
                out.filled.xyz.block<1, 3>(f, 3 * m) = X.block<1, 3>(f, static_cast<Eigen::Index>(3 * k));
                out.status[static_cast<std::size_t>(f)][static_cast<std::size_t>(m)] = MarkerFill::Filled;
            }
        }
    }
    return out;
}

}  // namespace

GapFillMethod parseGapFillMethod(const std::string& name) {
    if (name == "cluster") return GapFillMethod::Cluster;
    if (name == "lowrank") return GapFillMethod::LowRank;
    if (name == "spline") return GapFillMethod::Spline;
    throw Error("no gap-filling method '" + name + "' (methods: cluster, lowrank, spline)");
}

const char* toString(GapFillMethod method) {
    switch (method) {
        case GapFillMethod::Cluster: return "cluster";
        case GapFillMethod::LowRank: return "lowrank";
        case GapFillMethod::Spline: return "spline";
    }
    return "?";
}

std::vector<std::vector<std::pair<int, int>>> findMarkerGaps(const MarkerTrajectories& markers) {
    std::vector<std::vector<std::pair<int, int>>> gaps(markers.names.size());
    for (int m = 0; m < static_cast<int>(markers.names.size()); ++m)
        for (int f = 0; f < markers.getNumFrames(); ++f) {
            if (!isMissing(markers, f, m)) continue;
            int last = f;
            while (last + 1 < markers.getNumFrames() && isMissing(markers, last + 1, m)) ++last;
            gaps[static_cast<std::size_t>(m)].emplace_back(f, last);
            f = last;
        }
    return gaps;
}

TrialGapFill fillTrialGaps(const MarkerTrajectories& markers, GapFillMethod method, const GapFillSettings& settings, const Model* model) {
    switch (method) {
        case GapFillMethod::Cluster:
            if (!model) throw Error("gap filling by clusters needs the model whose bodies the markers are on (--model)");
            return fillByCluster(markers, settings, *model);
        case GapFillMethod::LowRank: return fillByLowRank(markers, settings);
        case GapFillMethod::Spline: return fillBySpline(markers, settings);
    }
    throw Error("unknown gap-filling method");
}

}  // namespace rtmsk
