// Forward kinematics against OpenSim 4.6 itself: at OpenSim's q, every model
// marker must land where OpenSim reported it (0.1 mm). This checks the loader,
// the joint functions and the frame conventions without any solver involved.
// The analytic Jacobian is checked against central finite differences.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "cases.hpp"
#include "multibody/kinematics.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "io/table_io.hpp"
#include "test_support.hpp"

using namespace rtmsk;
using namespace rtmsk::test;

namespace {

void checkForwardKinematics(const Case& c) {
    const Model model = loadOsimModel(data(c.model));
    const Table q = readTable(data(c.opensim46Ik));
    const Table loc = readTable(data(c.opensim46Markers));
    KinematicsData kin(model);
    double worst = 0;
    std::string worstMarker;
    int compared = 0;
    for (int r = 0; r < loc.time.size(); ++r) {
        const int qr = nearestRow(q.time, loc.time[r]);
        ASSERT_GE(qr, 0) << "no IK row at t=" << loc.time[r];
        calcPositionKinematics(model, kin, qFromRow(model, q, qr), false);
        for (std::size_t col = 0; col + 2 < loc.labels.size(); col += 3) {
            const std::string name = loc.labels[col].substr(0, loc.labels[col].size() - 3);
            const int m = model.findMarker(name);
            ASSERT_GE(m, 0) << "OpenSim reported marker '" << name << "' that the loaded model lacks";
            const Eigen::Vector3d ref(loc.data(r, col), loc.data(r, col + 1), loc.data(r, col + 2));
            const double err = (calcMarkerLocation(model, kin, m) - ref).norm();
            if (err > worst) worst = err, worstMarker = name;
            ++compared;
        }
    }
    std::printf("case %s: %d marker positions, worst %.4f mm (%s)\n", c.letter, compared, 1e3 * worst, worstMarker.c_str());
    // OpenSim prints 8 decimals (0.01 mm); 0.1 mm leaves room for that rounding only.
    EXPECT_LT(worst, 1e-4) << "case " << c.letter << " worst marker " << worstMarker;
    EXPECT_GT(compared, 1000);
}

void checkJacobian(const Case& c) {
    const Model model = loadOsimModel(data(c.model));
    const Table q = readTable(data(c.opensim46Ik));
    KinematicsData kin(model), kinPlus(model), kinMinus(model);
    const int nq = model.getNumCoordinates();
    double worst = 0;
    for (int r : {0, static_cast<int>(q.time.size() / 2)}) {
        const Eigen::VectorXd q0 = qFromRow(model, q, r);
        calcPositionKinematics(model, kin, q0, true);
        for (int m = 0; m < static_cast<int>(model.markers.size()); ++m) {
            Eigen::Matrix3Xd J = Eigen::Matrix3Xd::Zero(3, nq);
            calcStationJacobian(model, kin, model.markers[m].body, calcMarkerLocation(model, kin, m), J);
            for (int k = 0; k < nq; ++k) {
                const double h = 1e-6;
                Eigen::VectorXd qp = q0, qm = q0;
                qp[k] += h;
                qm[k] -= h;
                calcPositionKinematics(model, kinPlus, qp, false);
                calcPositionKinematics(model, kinMinus, qm, false);
                const Eigen::Vector3d fd = (calcMarkerLocation(model, kinPlus, m) - calcMarkerLocation(model, kinMinus, m)) / (2 * h);
                worst = std::max(worst, (fd - J.col(k)).norm());
            }
        }
    }
    std::printf("case %s: Jacobian worst deviation from finite differences %.2e\n", c.letter, worst);
    EXPECT_LT(worst, 1e-7);
}

}  // namespace

TEST(ForwardKinematics, MatchesOpenSim46MarkersCaseA) { checkForwardKinematics(kCaseA); }
TEST(ForwardKinematics, MatchesOpenSim46MarkersCaseJ) { checkForwardKinematics(kCaseJ); }
TEST(ForwardKinematics, MatchesOpenSim46MarkersCaseL) { checkForwardKinematics(kCaseL); }

// A pass over some joints (IK skips subtrees no task observes) computes
// exactly what the full pass does for those joints' bodies and coordinates,
// and leaves every other body's pose as it was and its screws zero.
TEST(PartialKinematics, ListedJointsMatchTheFullPassExactly) {
    const Model model = loadOsimModel(data(kCaseL.model));
    const Table q = readTable(data(kCaseL.opensim46Ik));
    const Eigen::VectorXd q0 = qFromRow(model, q, static_cast<int>(q.time.size() / 2));
    KinematicsData full(model), partial(model);
    calcPositionKinematics(model, full, q0, true);
    // The pelvis and the right leg down to the tibia: a subset closed under parents, in model order.
    std::vector<int> joints;
    std::vector<char> listedBody(model.bodies.size(), 0);
    listedBody[0] = 1;
    for (int j : model.jointOrder) {
        const Joint& joint = model.joints[static_cast<std::size_t>(j)];
        if (listedBody[static_cast<std::size_t>(joint.parentBody)] &&
            (joint.name == "ground_pelvis" || joint.name == "hip_r" || joint.name == "walker_knee_r")) {
            joints.push_back(j);
            listedBody[static_cast<std::size_t>(joint.childBody)] = 1;
        }
    }
    ASSERT_EQ(joints.size(), 3u);
    calcPositionKinematics(model, partial, q0, true, joints);
    const Transform untouched;
    int comparedCoordinates = 0;
    for (std::size_t b = 0; b < model.bodies.size(); ++b) {
        const Transform& expected = listedBody[b] ? full.X_GB[b] : untouched;
        EXPECT_EQ(partial.X_GB[b].R, expected.R) << model.bodies[b].name;
        EXPECT_EQ(partial.X_GB[b].p, expected.p) << model.bodies[b].name;
    }
    for (int c = 0; c < model.getNumCoordinates(); ++c) {
        const int joint = model.coordinates[static_cast<std::size_t>(c)].joint;
        const bool listed = std::find(joints.begin(), joints.end(), joint) != joints.end();
        comparedCoordinates += listed;
        EXPECT_EQ(partial.axis.col(c), listed ? Eigen::Vector3d(full.axis.col(c)) : Eigen::Vector3d::Zero().eval())
            << model.coordinates[static_cast<std::size_t>(c)].name;
        EXPECT_EQ(partial.linear.col(c), listed ? Eigen::Vector3d(full.linear.col(c)) : Eigen::Vector3d::Zero().eval())
            << model.coordinates[static_cast<std::size_t>(c)].name;
        if (listed) EXPECT_EQ(partial.origin.col(c), full.origin.col(c)) << model.coordinates[static_cast<std::size_t>(c)].name;
    }
    EXPECT_EQ(comparedCoordinates, 10);  // pelvis 6, hip 3, knee 1
}

TEST(MarkerJacobian, MatchesFiniteDifferencesGait2392) { checkJacobian(kCaseJ); }
TEST(MarkerJacobian, MatchesFiniteDifferencesRajagopal) { checkJacobian(kCaseL); }

// Our kinematics against Simbody's own, on the system our loader builds:
// every body pose must agree to rounding at OpenSim's q.
#include "reference/simbody_system.hpp"

namespace {
void checkAgainstSimbody(const Case& c) {
    const Model model = loadOsimModel(data(c.model));
    SimbodySystem sys(model);
    SimTK::State state = sys.updDefaultState();
    const Table q = readTable(data(c.opensim46Ik));
    KinematicsData kin(model);
    double worst = 0;
    for (int r = 0; r < q.time.size(); r += 5) {
        const Eigen::VectorXd qr = qFromRow(model, q, r);
        calcPositionKinematics(model, kin, qr, false);
        sys.setQ(state, qr);
        sys.updSystem().realize(state, SimTK::Stage::Position);
        for (std::size_t b = 1; b < model.bodies.size(); ++b) {
            const SimTK::Transform& X = sys.getMobilizedBody(static_cast<int>(b)).getBodyTransform(state);
            for (int i = 0; i < 3; ++i) {
                worst = std::max(worst, std::abs(X.p()[i] - kin.X_GB[b].p[i]));
                for (int j = 0; j < 3; ++j) worst = std::max(worst, std::abs(X.R().asMat33()(i, j) - kin.X_GB[b].R(i, j)));
            }
        }
    }
    std::printf("case %s: largest difference from Simbody body poses %.2e\n", c.letter, worst);
    EXPECT_LT(worst, 1e-12);
}
}  // namespace

TEST(SimbodyCrossCheck, BodyPosesCaseA) { checkAgainstSimbody(kCaseA); }
TEST(SimbodyCrossCheck, BodyPosesCaseJ) { checkAgainstSimbody(kCaseJ); }
TEST(SimbodyCrossCheck, BodyPosesCaseL) { checkAgainstSimbody(kCaseL); }
