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
            EXPECT_EQ(model.paths[p].wrapCount, 0) << muscles[m];
            ours(r, static_cast<Eigen::Index>(m)) = calcStraightPathLength(model.paths[p], k, q.row(r).transpose());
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
            EXPECT_NEAR(length, calcStraightPathLength(path, kf, qi), 1e-14);
            for (int c = 0; c < qi.size(); ++c) {
                Eigen::VectorXd qp = qi, qm = qi;
                qp[c] += h;
                qm[c] -= h;
                bool switched = false;
                for (const auto& p : path.points) switched |= isPathPointActive(p, qp) != isPathPointActive(p, qm);
                if (switched) continue;
                calcPositionKinematics(model, kf, qp, false);
                const double lp = calcStraightPathLength(path, kf, qp);
                calcPositionKinematics(model, kf, qm, false);
                const double lm = calcStraightPathLength(path, kf, qm);
                const double fd = -(lp - lm) / (2 * h);
                worst = std::max(worst, std::abs(r[c] - fd));
                EXPECT_NEAR(r[c], fd, 1e-8) << path.force << " about " << model.coordinates[c].name;
                ++compared;
            }
        }
    }
    std::printf("moment arms vs -dL/dq by central differences: %d compared, worst %.3g m\n", compared, worst);
}

}  // namespace
}  // namespace rtmsk
