#include "multibody/geometry_path.hpp"

#include <array>
#include <cmath>
#include <limits>

#include "common/check.hpp"
#include "multibody/wrapping.hpp"

namespace rtmsk {

bool isPathPointActive(const PathPoint& point, const Eigen::VectorXd& q) {
    if (point.kind != PathPoint::Kind::Conditional) return true;
    const double value = q[point.rangeCoordinate];
    return value >= point.rangeMin - kConditionalRangeSlack && value <= point.rangeMax + kConditionalRangeSlack;
}

Eigen::Vector3d calcPathPointLocationInBody(const PathPoint& point, const Eigen::VectorXd& q) {
    Eigen::Vector3d inFrame = point.location;
    if (point.kind == PathPoint::Kind::Moving)
        for (int k = 0; k < 3; ++k) {
            const int c = point.locationCoordinate[k];
            inFrame[k] = point.locationFunction[k].calcValue(c >= 0 ? q[c] : 0.0);
        }
    return point.X_BF * inFrame;
}

namespace {

// One point of the path in the pose: an active path point, or a tangent
// point of a wrap (OpenSim's PathWrapPoint), fixed on the wrap object's body.
// Trivially constructible, so the stack array of them costs nothing until filled.
struct PathStop {
    const PathPoint* point;  // null for a tangent point
    int wrap;                // the tangent point's PathWrap, in path.wraps; -1 for a path point
    int wrapObject;          // -1 for a path point
    int body;
    Eigen::Vector3d x;       // in ground
    double surfaceLength;    // r2: over the surface from r1
};

// The path in the pose, on the stack: calcPathLength runs per frame.
class CurrentPath {
public:
    CurrentPath(const Model& model, const GeometryPath& path, const KinematicsData& data, const Eigen::VectorXd& q) {
        for (const PathPoint& p : path.points)
            if (isPathPointActive(p, q)) {
                stops_[static_cast<std::size_t>(size_++)] = {&p, -1, -1, p.body, data.X_GB[static_cast<std::size_t>(p.body)] * calcPathPointLocationInBody(p, q), 0};
            }
        applyWraps(model, path, data, q);
    }
    int size() const { return size_; }
    const PathStop& operator[](int i) const { return stops_[static_cast<std::size_t>(i)]; }

    // OpenSim's calcPathLength: straight segments, and the surface between a
    // wrap object's two tangent points.
    double calcLength() const {
        double length = 0;
        for (int i = 1; i < size_; ++i) {
            const PathStop &a = (*this)[i - 1], &b = (*this)[i];
            length += (a.wrapObject >= 0 && a.wrapObject == b.wrapObject) ? b.surfaceLength : (b.x - a.x).norm();
        }
        return length;
    }

private:
    static constexpr int kMaxWraps = kMaxPathStops / 2;

    void erase(int i) {
        for (int k = i; k + 1 < size_; ++k) stops_[static_cast<std::size_t>(k)] = stops_[static_cast<std::size_t>(k + 1)];
        --size_;
    }
    void insert(int i, const PathStop& s) {
        for (int k = size_; k > i; --k) stops_[static_cast<std::size_t>(k)] = stops_[static_cast<std::size_t>(k - 1)];
        stops_[static_cast<std::size_t>(i)] = s;
        ++size_;
    }
    void removeTangentPoints(int wrap) {
        for (int j = 0; j < size_; ++j)
            if ((*this)[j].wrap == wrap) {
                erase(j);
                erase(j);
                return;
            }
    }
    int find(const PathPoint* p) const {
        for (int j = 0; j < size_; ++j)
            if ((*this)[j].point == p) return j;
        return -1;
    }

    // OpenSim's GeometryPath::applyWrapObjects, step for step.
    void applyWraps(const Model& model, const GeometryPath& path, const KinematicsData& data, const Eigen::VectorXd& q) {
        const int numWraps = static_cast<int>(path.wraps.size());
        if (numWraps < 1) return;
        std::array<int, kMaxWraps> order{};
        std::array<WrapOutcome, kMaxWraps> result{};
        for (int i = 0; i < numWraps; ++i) order[static_cast<std::size_t>(i)] = i;
        const int numPoints = static_cast<int>(path.points.size());
        const int maxPasses = numWraps < 2 ? 1 : 8;
        double lastLength = std::numeric_limits<double>::infinity();
        for (int pass = 0; pass < maxPasses; ++pass) {
            for (int i = 0; i < numWraps; ++i) {
                const int w = order[static_cast<std::size_t>(i)];
                result[static_cast<std::size_t>(i)] = WrapOutcome::NoWrap;
                const PathWrap& pw = path.wraps[static_cast<std::size_t>(w)];
                const WrapObject& wo = model.wrapObjects[static_cast<std::size_t>(pw.wrapObject)];
                removeTangentPoints(w);
                if (!wo.active) continue;
                // The range's first and last active points, then their places in the current path.
                const int wrapStart = pw.startPoint < 1 ? 0 : pw.startPoint - 1;
                const int wrapEnd = pw.endPoint < 1 ? numPoints - 1 : pw.endPoint - 1;
                int first = wrapStart, last = wrapEnd;
                while (first <= wrapEnd && !isPathPointActive(path.points[static_cast<std::size_t>(first)], q)) ++first;
                if (first > wrapEnd) return;
                while (last >= wrapStart && !isPathPointActive(path.points[static_cast<std::size_t>(last)], q)) --last;
                if (last < wrapStart) return;
                const int start = find(&path.points[static_cast<std::size_t>(first)]), end = find(&path.points[static_cast<std::size_t>(last)]);
                if (start < 0 || end < 0) return;

                const Transform X_GW = data.X_GB[static_cast<std::size_t>(wo.body)] * wo.X_BW, X_WG = X_GW.inverse();
                SegmentWrap best;
                int bestEnd = -1;
                double leastChange = std::numeric_limits<double>::infinity();
                for (int pt1 = start; pt1 < end; ++pt1) {
                    const PathStop &a = (*this)[pt1], &b = (*this)[pt1 + 1];
                    if (a.wrapObject >= 0 && b.wrapObject >= 0 && a.wrapObject == b.wrapObject) continue;
                    const Eigen::Vector3d p1 = X_WG * a.x, p2 = X_WG * b.x;
                    SegmentWrap wr;
                    const WrapOutcome outcome = calcSegmentWrap(wo, pw.method, numWraps == 1, p1, p2, wr);
                    result[static_cast<std::size_t>(i)] = outcome;
                    if (outcome == WrapOutcome::MandatoryWrap) {
                        best = wr;
                        bestEnd = pt1 + 1;
                        break;
                    }
                    if (outcome == WrapOutcome::Wrapped) {
                        const double change = (p1 - wr.r1).norm() + wr.surfaceLength + (wr.r2 - p2).norm() - (p2 - p1).norm();
                        if (change < leastChange) {
                            best = wr;
                            bestEnd = pt1 + 1;
                            leastChange = change;
                        }
                    }
                }
                if (bestEnd < 0) continue;
                insert(bestEnd, {nullptr, w, pw.wrapObject, wo.body, X_GW * best.r1, 0});
                insert(bestEnd + 1, {nullptr, w, pw.wrapObject, wo.body, X_GW * best.r2, best.surfaceLength});
            }
            const double length = calcLength();
            if (std::abs(length - lastLength) < 0.0005) break;
            lastLength = length;
            // The first wrap missed and the second had a point inside it: try them the other way round.
            if (pass == 0 && numWraps > 1 && result[0] == WrapOutcome::NoWrap && result[1] == WrapOutcome::InsideRadius) {
                order[0] = 1;
                order[1] = 0;
                removeTangentPoints(0);
            }
        }
    }

    std::array<PathStop, kMaxPathStops> stops_;  // the first size_ are filled
    int size_ = 0;
};

}  // namespace

double calcPathLength(const Model& model, const GeometryPath& path, const KinematicsData& data, const Eigen::VectorXd& q) {
    checkSize("calcPathLength", "q", q.size(), model.getNumCoordinates());
    checkSize("calcPathLength", "the poses' bodies", data.X_GB.size(), model.bodies.size());
    return CurrentPath(model, path, data, q).calcLength();
}

double calcPathLengthAndMomentArms(const Model& model, const GeometryPath& path, const KinematicsData& data, const Eigen::VectorXd& q,
                                   Eigen::Ref<Eigen::VectorXd> momentArms) {
    checkSize("calcPathLengthAndMomentArms", "q", q.size(), model.getNumCoordinates());
    checkSize("calcPathLengthAndMomentArms", "momentArms", momentArms.size(), model.getNumCoordinates());
    checkSize("calcPathLengthAndMomentArms", "the poses' bodies", data.X_GB.size(), model.bodies.size());
    momentArms.setZero();
    const CurrentPath current(model, path, data, q);
    // dL/dx_i = e_(i-1) - e_i for the unit vectors e of the segments into and
    // out of stop i, so each stop adds (e_(i-1) - e_i) . dx_i/dq. Between a
    // wrap's tangent points the chord stands in for the surface: both ends
    // are fixed on one body, so its terms cancel, as the tension's do.
    auto addStop = [&](const PathStop& s, const Eigen::Vector3d& dLdx) {
        model.forEachCoordinateMoving(s.body, [&](int c) { momentArms[c] -= dLdx.dot(calcStationRate(data, c, s.x)); });
        if (!s.point || s.point->kind != PathPoint::Kind::Moving) return;
        const PathPoint& p = *s.point;
        const Eigen::Matrix3d R = data.X_GB[static_cast<std::size_t>(p.body)].R * p.X_BF.R;
        for (int k = 0; k < 3; ++k) {
            const int c = p.locationCoordinate[k];
            if (c >= 0) momentArms[c] -= dLdx.dot(R.col(k)) * p.locationFunction[k].calc(q[c]).df;
        }
    };
    Eigen::Vector3d in = Eigen::Vector3d::Zero();
    for (int i = 0; i < current.size(); ++i) {
        Eigen::Vector3d out = Eigen::Vector3d::Zero();
        if (i + 1 < current.size()) {
            const Eigen::Vector3d d = current[i + 1].x - current[i].x;
            const double segment = d.norm();
            if (segment > 0) out = d / segment;
        }
        addStop(current[i], in - out);
        in = out;
    }
    return current.calcLength();
}

namespace {
// d(point in ground)/dq_c of a moving path point, per coordinate it moves with: calls fn(c, derivative).
template <class Fn>
void forEachPointRate(const PathPoint& point, const KinematicsData& data, const Eigen::VectorXd& q, Fn&& fn) {
    const Eigen::Matrix3d R = data.X_GB[static_cast<std::size_t>(point.body)].R * point.X_BF.R;
    for (int k = 0; k < 3; ++k) {
        const int c = point.locationCoordinate[k];
        if (c < 0) continue;
        const double slope = point.locationFunction[k].calc(q[c]).df;
        if (slope != 0.0) fn(c, Eigen::Vector3d(slope * R.col(k)));
    }
}
}  // namespace

void addPathTensionLoads(const Model& model, const GeometryPath& path, const KinematicsData& data, const Eigen::VectorXd& q, double tension,
                         std::vector<AppliedLoad>& loads, Eigen::Ref<Eigen::VectorXd> mobilityForces) {
    checkSize("addPathTensionLoads", "q", q.size(), model.getNumCoordinates());
    checkSize("addPathTensionLoads", "mobilityForces", mobilityForces.size(), model.getNumCoordinates());
    const CurrentPath current(model, path, data, q);
    const auto pull = [&](const PathStop& at, const Eigen::Vector3d& force) {
        AppliedLoad l;
        l.body = at.body;
        l.force = force;  // forceFrame and pointFrame 0: ground
        l.hasPoint = true;
        l.point = at.x;
        loads.push_back(l);
        if (at.point && at.point->kind == PathPoint::Kind::Moving)
            forEachPointRate(*at.point, data, q, [&](int c, const Eigen::Vector3d& rate) { mobilityForces[c] += rate.dot(force); });
    };
    for (int i = 0; i + 1 < current.size(); ++i) {
        const PathStop &a = current[i], &b = current[i + 1];
        if (a.body == b.body) continue;  // within a body (a wrap's surface among them): internal
        const Eigen::Vector3d d = b.x - a.x;
        const double length = d.norm();
        // Coincident stops (an infeasible wrap): no direction, as OpenSim's NaN, but never silently.
        const Eigen::Vector3d direction = length > 0 ? Eigen::Vector3d(d / length) : Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
        pull(a, tension * direction);
        pull(b, -tension * direction);
    }
}

}  // namespace rtmsk
