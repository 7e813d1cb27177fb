// Muscle paths against OpenSim 4.6's MuscleAnalysis of case J (gait2392,
// 92 muscles, the AnalyzeTool's coordinates: the 4.6 IK result filtered at
// 6 Hz) and against finite differences of the length (the moment arm
// identity r = -dL/dq).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "cases.hpp"
#include "io/table_io.hpp"
#include "multibody/geometry_path.hpp"
#include "multibody/kinematics.hpp"
#include "multibody/wrapping.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "test_support.hpp"
#include "tools/id_tool.hpp"

namespace rtmsk {
namespace {

using test::data;
const std::string kSo = "opensim46/caseJ_so/subject01_walk1_MuscleAnalysis_";

void printWorst(const char* what, const std::vector<test::ColumnAgreement>& a) {
    std::printf("%-30s worst RMS:", what);
    for (std::size_t i = 0; i < std::min<std::size_t>(5, a.size()); ++i)
        std::printf(" %s %.1e m (max %.1e)", a[i].name.c_str(), a[i].rms, a[i].max);
    std::printf("\n");
}

struct CaseJPaths : ::testing::Test {
    static inline Model model;
    static inline Table lengths;
    static inline std::vector<std::string> muscles;
    static inline Eigen::MatrixXd q;  // rows: the analysis' times
    static void SetUpTestSuite() {
        model = loadOsimModel(data(test::kCaseJ.model));
        lengths = readTable(data(kSo + "Length.sto"));
        muscles = lengths.labels;
        const Table ik = readTable(data(test::kCaseJ.opensim46Ik));
        const CoordinateTrajectories traj = prepareCoordinates(model, ik, 6.0, ik.file);
        q.resize(lengths.time.size(), model.getNumCoordinates());
        const int n = model.getNumCoordinates();
        Eigen::VectorXd qi(n), qd(n), qdd(n);
        for (Eigen::Index r = 0; r < lengths.time.size(); ++r) {
            traj.calc(model, lengths.time[r], qi, qd, qdd);
            q.row(r) = qi.transpose();
        }
    }
};

TEST_F(CaseJPaths, LengthsEqualOpenSimsMuscleAnalysis) {
    ASSERT_EQ(muscles.size(), 92u);
    KinematicsData k(model);
    Eigen::MatrixXd ours(q.rows(), static_cast<Eigen::Index>(muscles.size()));
    for (Eigen::Index r = 0; r < q.rows(); ++r) {
        calcPositionKinematics(model, k, q.row(r).transpose(), false);
        for (std::size_t m = 0; m < muscles.size(); ++m) {
            const int p = model.findPath(muscles[m]);
            ASSERT_GE(p, 0) << muscles[m];
            EXPECT_TRUE(model.paths[p].wraps.empty()) << muscles[m];
            ours(r, static_cast<Eigen::Index>(m)) = calcPathLength(model, model.paths[p], k, q.row(r).transpose());
        }
    }
    const auto a = test::compareColumns(lengths, muscles, ours);
    printWorst("muscle-tendon length", a);
    // The issue asks for 0.1 mm; the files hold 8 decimals, and we agree to their last digit.
    for (const auto& m : a) EXPECT_LE(m.max, 6e-9) << m.name;
}

TEST_F(CaseJPaths, MomentArmsEqualOpenSimsMuscleAnalysis) {
    KinematicsData k(model);
    Eigen::VectorXd r(model.getNumCoordinates());
    for (const char* coordinate : {"hip_flexion_r", "hip_adduction_r", "hip_rotation_r", "knee_angle_r", "ankle_angle_r", "subtalar_angle_r"}) {
        const Table reference = readTable(data(kSo + "MomentArm_" + coordinate + ".sto"));
        const int c = model.findCoordinate(coordinate);
        ASSERT_GE(c, 0);
        ASSERT_EQ(reference.time.size(), q.rows());
        Eigen::MatrixXd ours(q.rows(), static_cast<Eigen::Index>(muscles.size()));
        for (Eigen::Index row = 0; row < q.rows(); ++row) {
            const Eigen::VectorXd qi = q.row(row).transpose();
            calcPositionKinematics(model, k, qi, true);
            for (std::size_t m = 0; m < muscles.size(); ++m) {
                calcPathLengthAndMomentArms(model, model.paths[model.findPath(muscles[m])], k, qi, r);
                ours(row, static_cast<Eigen::Index>(m)) = r[c];
            }
        }
        const auto a = test::compareColumns(reference, muscles, ours);
        printWorst((std::string("moment arm ") + coordinate).c_str(), a);
        for (const auto& m : a) EXPECT_LE(m.max, 6e-9) << m.name << " about " << coordinate;
    }
}

// r_c = -dL/dq_c against central differences (h = 1e-6) in 50 poses around
// the trial's, every muscle and coordinate; a conditional point switching
// within the step leaves that muscle out of that pose.
TEST_F(CaseJPaths, MomentArmsAreMinusTheLengthsDerivative) {
    KinematicsData k(model), kf(model);
    Eigen::VectorXd r(model.getNumCoordinates());
    std::mt19937 rng(3);
    std::normal_distribution<double> noise(0, 0.1);
    const double h = 1e-6;
    double worst = 0;
    int compared = 0;
    for (int pose = 0; pose < 50; ++pose) {
        Eigen::VectorXd qi = q.row(pose % q.rows()).transpose();
        for (int c = 0; c < qi.size(); ++c) qi[c] += test::isTranslation(model, c) ? 0.1 * noise(rng) : noise(rng);
        calcPositionKinematics(model, k, qi, true);
        for (const auto& path : model.paths) {
            const double length = calcPathLengthAndMomentArms(model, path, k, qi, r);
            calcPositionKinematics(model, kf, qi, false);
            EXPECT_NEAR(length, calcPathLength(model, path, kf, qi), 1e-14);
            for (int c = 0; c < qi.size(); ++c) {
                Eigen::VectorXd qp = qi, qm = qi;
                qp[c] += h;
                qm[c] -= h;
                bool switched = false;
                for (const auto& p : path.points) switched |= isPathPointActive(p, qp) != isPathPointActive(p, qm);
                if (switched) continue;
                calcPositionKinematics(model, kf, qp, false);
                const double lp = calcPathLength(model, path, kf, qp);
                calcPositionKinematics(model, kf, qm, false);
                const double lm = calcPathLength(model, path, kf, qm);
                const double fd = -(lp - lm) / (2 * h);
                worst = std::max(worst, std::abs(r[c] - fd));
                EXPECT_NEAR(r[c], fd, 1e-8) << path.force << " about " << model.coordinates[c].name;
                ++compared;
            }
        }
    }
    std::printf("moment arms vs -dL/dq by central differences: %d compared, worst %.3g m\n", compared, worst);
}

// Single segments against the closed form of the shortest path over the
// shape: the two tangent lines and the arc between their tangent points, in
// the plane of the ends and the centre (sphere), or across the axis
// (cylinder). An ellipsoid with equal radii is that sphere, walked as a
// 1 mm polyline, so it agrees to the polyline's chord error.
double shortestOverCircle(double radius, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2) {
    const double d1 = p1.norm(), d2 = p2.norm();
    const double theta = std::acos(p1.dot(p2) / (d1 * d2));
    const double arc = theta - std::acos(radius / d1) - std::acos(radius / d2);
    return std::sqrt(d1 * d1 - radius * radius) + std::sqrt(d2 * d2 - radius * radius) + radius * arc;
}

TEST(WrappedPaths, SegmentsOverSpheresCylindersToriAndRoundEllipsoidsAreShortest) {
    WrapObject sphere, cylinder, ellipsoid;
    sphere.shape = WrapObject::Shape::Sphere;
    sphere.radius = 0.03;
    cylinder.shape = WrapObject::Shape::Cylinder;
    cylinder.radius = 0.03;
    cylinder.length = 0.2;
    ellipsoid.shape = WrapObject::Shape::Ellipsoid;
    ellipsoid.radii = Eigen::Vector3d::Constant(0.03);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-1, 1);
    int wrapped = 0;
    double worstSphere = 0, worstCylinder = 0, worstEllipsoid = 0;
    for (int trial = 0; trial < 200; ++trial) {
        // Ends 4-10 cm out on either side, the line between them passing within the radius.
        const double a = M_PI * u(rng), spread = 2.2 + 0.6 * u(rng), d1 = 0.07 + 0.03 * u(rng), d2 = 0.07 + 0.03 * u(rng);
        Eigen::Vector3d p1(d1 * std::cos(a), d1 * std::sin(a), 0), p2(d2 * std::cos(a + spread), d2 * std::sin(a + spread), 0);
        const double exact = shortestOverCircle(0.03, p1, p2);
        const double along = std::clamp(-p1.dot(p2 - p1) / (p2 - p1).squaredNorm(), 0.0, 1.0);
        const bool crosses = (p1 + along * (p2 - p1)).norm() < 0.03;
        SegmentWrap w;
        const WrapOutcome onCylinder = calcSegmentWrap(cylinder, PathWrap::Method::Hybrid, true, p1, p2, w);
        EXPECT_EQ(onCylinder == WrapOutcome::MandatoryWrap, crosses) << trial;
        if (onCylinder == WrapOutcome::MandatoryWrap) {
            ++wrapped;
            worstCylinder = std::max(worstCylinder, std::abs((p1 - w.r1).norm() + w.surfaceLength + (w.r2 - p2).norm() - exact));
            EXPECT_NEAR(w.r1.head<2>().norm(), 0.03, 1e-12);
        }
        // Tilt the plane of the ends for the sphere and the ellipsoid.
        const Eigen::Matrix3d R = rotationBodyFixedXYZ(Eigen::Vector3d(u(rng), u(rng), u(rng)));
        p1 = R * p1;
        p2 = R * p2;
        if (calcSegmentWrap(sphere, PathWrap::Method::Hybrid, true, p1, p2, w) != WrapOutcome::NoWrap) {
            worstSphere = std::max(worstSphere, std::abs((p1 - w.r1).norm() + w.surfaceLength + (w.r2 - p2).norm() - exact));
            EXPECT_NEAR(w.r2.norm(), 0.03, 1e-12);
        }
        if (calcSegmentWrap(ellipsoid, PathWrap::Method::Hybrid, true, p1, p2, w) == WrapOutcome::MandatoryWrap)
            worstEllipsoid = std::max(worstEllipsoid, std::abs((p1 - w.r1).norm() + w.surfaceLength + (w.r2 - p2).norm() - exact));
    }
    std::printf("%d segments wrapped; length vs the shortest path: sphere %.2e m, cylinder %.2e m, round ellipsoid %.2e m\n", wrapped,
                worstSphere, worstCylinder, worstEllipsoid);
    EXPECT_GT(wrapped, 50);
    EXPECT_LT(worstSphere, 1e-12);
    EXPECT_LT(worstCylinder, 1e-12);
    EXPECT_LT(worstEllipsoid, 1e-5);  // a 1 mm chord over a 3 cm radius falls short of the arc by 1e-4 of it
    // Ends inside, or a line that misses: no wrap, and the outcome says which.
    SegmentWrap w;
    EXPECT_EQ(calcSegmentWrap(sphere, PathWrap::Method::Hybrid, true, {0.01, 0, 0}, {0.1, 0, 0}, w), WrapOutcome::InsideRadius);
    EXPECT_EQ(calcSegmentWrap(cylinder, PathWrap::Method::Hybrid, true, {0.1, 0.05, 0}, {-0.1, 0.05, 0}, w), WrapOutcome::NoWrap);
    EXPECT_EQ(calcSegmentWrap(ellipsoid, PathWrap::Method::Hybrid, true, {0.1, 0.05, 0}, {-0.1, 0.05, 0}, w), WrapOutcome::NoWrap);
    // A quadrant keeps the wrap on its side: +y, so a line passing below wraps over the top, the long way.
    cylinder.wrapAxis = 1;
    cylinder.wrapSign = 1;
    const Eigen::Vector3d below1(0.1, -0.02, 0), below2(-0.1, -0.02, 0);
    ASSERT_NE(calcSegmentWrap(cylinder, PathWrap::Method::Hybrid, true, below1, below2, w), WrapOutcome::NoWrap);
    EXPECT_GT(w.r1.y(), 0);
    EXPECT_GT(w.r2.y(), 0);
    EXPECT_GT((below1 - w.r1).norm() + w.surfaceLength + (w.r2 - below2).norm(), shortestOverCircle(0.03, below1, below2));

    // A torus (centre circle 5 cm about z, tube 1 cm): a segment through the
    // hole that cuts the tube wraps round the tube's inner side, in the plane
    // of the segment and the torus' axis; one that clears the tube does not wrap.
    WrapObject torus;
    torus.shape = WrapObject::Shape::Torus;
    torus.radius = 0.01;
    torus.outerRadius = 0.05;
    double worstTorus = 0;
    for (double x0 : {0.041, 0.043, 0.045, 0.047, 0.049})
        for (double heading : {0.0, 1.0, 2.5, -2.0}) {
            const Eigen::Matrix3d Rz = Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ()).toRotationMatrix();
            const Eigen::Vector3d t1 = Rz * Eigen::Vector3d(x0, 0, -0.08), t2 = Rz * Eigen::Vector3d(x0, 0, 0.06);
            ASSERT_EQ(calcSegmentWrap(torus, PathWrap::Method::Hybrid, true, t1, t2, w), WrapOutcome::Wrapped) << x0;
            const Eigen::Vector3d centre = Rz * Eigen::Vector3d(0.05, 0, 0);
            const double exact = shortestOverCircle(0.01, t1 - centre, t2 - centre);
            worstTorus = std::max(worstTorus, std::abs((t1 - w.r1).norm() + w.surfaceLength + (w.r2 - t2).norm() - exact));
            EXPECT_LT((Rz.transpose() * w.r1).x(), 0.05);  // the hole's side of the tube
        }
    std::printf("torus: length vs the shortest path over its tube %.2e m\n", worstTorus);
    EXPECT_LT(worstTorus, 1e-12);
    EXPECT_EQ(calcSegmentWrap(torus, PathWrap::Method::Hybrid, true, {0.02, 0, -0.08}, {0.02, 0, 0.06}, w), WrapOutcome::NoWrap);
}

// Case O's arm26: six muscles over two cylinders and two ellipsoids (one
// PathWrap with a point range, one path with three wraps). Moment arms
// against central differences of the wrapped length over the shoulder's and
// elbow's range; each path's wrap must engage somewhere, or the check would
// be of straight lines. Over a wrap the identity holds only as far as the
// tangent points are those of the shortest path: OpenSim's cylinder leaves
// them where its construction puts them when a path wraps once, and its
// ellipsoid approximates the path by a plane section sampled every
// millimetre. So the bound here is relative (1 % RMS, 3 % worst, of the
// path's largest moment arm), and a path without wraps is held to 1e-8 m.
TEST(WrappedPaths, Arm26MomentArmsAreMinusTheLengthsDerivative) {
    const Model model = loadOsimModel(data("opensim-core/Applications/Analyze/tests/resources/arm26.osim"));
    ASSERT_EQ(model.wrapObjects.size(), 4u);
    KinematicsData k(model), kf(model);
    const int n = model.getNumCoordinates();
    Eigen::VectorXd r(n);
    const double h = 1e-5;
    for (const auto& path : model.paths) {
        double worst = 0, sumSquares = 0, largest = 0, wrapEffect = 0;
        int count = 0;
        for (double shoulder = -0.5; shoulder <= 1.5; shoulder += 0.25)
            for (double elbow = 0.05; elbow <= 2.3; elbow += 0.15) {
                Eigen::VectorXd qi = model.getDefaultQ();
                qi[0] = shoulder;
                qi[1] = elbow;
                calcPositionKinematics(model, k, qi, true);
                const double length = calcPathLengthAndMomentArms(model, path, k, qi, r);
                GeometryPath straight = path;
                straight.wraps.clear();
                wrapEffect = std::max(wrapEffect, length - calcPathLength(model, straight, k, qi));
                for (int c = 0; c < n; ++c) {
                    Eigen::VectorXd qp = qi, qm = qi;
                    qp[c] += h;
                    qm[c] -= h;
                    calcPositionKinematics(model, kf, qp, false);
                    const double lp = calcPathLength(model, path, kf, qp);
                    calcPositionKinematics(model, kf, qm, false);
                    const double lm = calcPathLength(model, path, kf, qm);
                    const double error = std::abs(r[c] + (lp - lm) / (2 * h));
                    worst = std::max(worst, error);
                    sumSquares += error * error;
                    ++count;
                    largest = std::max(largest, std::abs(r[c]));
                }
            }
        const double rms = std::sqrt(sumSquares / count);
        std::printf("%-9s %zu wrap(s): lengthened by up to %.2f mm; |r| up to %.1f mm; |r + dL/dq| RMS %.2e m, worst %.2e m\n", path.force.c_str(),
                    path.wraps.size(), 1e3 * wrapEffect, 1e3 * largest, rms, worst);
        if (path.wraps.empty()) {
            EXPECT_LT(worst, 1e-8) << path.force;
            continue;
        }
        EXPECT_GT(wrapEffect, 1e-3) << path.force;
        EXPECT_LT(rms, 0.01 * largest) << path.force;
        EXPECT_LT(worst, 0.03 * largest) << path.force;
    }
}

}  // namespace
}  // namespace rtmsk
