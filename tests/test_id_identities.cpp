// Inverse dynamics against identities nobody tuned:
//  - ID = M q'' - M q''_free, with M and the free acceleration from Simbody's
//    forward dynamics (articulated-body recursion, a separate code path);
//  - our recursion equals Simbody's residual forces (OpenSim's solver);
//  - a force on a body at rest gives tau = -J^T f, J from our own kinematics;
//  - every joint load projects onto the joint's screw axes as that joint's
//    generalized forces; in a static pose with one force the knee load is
//    the force transmitted and its moment is r x F.
#include <gtest/gtest.h>

#include <memory>

#include "rtmsk/driver_lab.hpp"
#include "cases.hpp"
#include "tools/id_tool.hpp"
#include "algorithm/inverse_dynamics.hpp"
#include "multibody/kinematics.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "reference/simbody_inverse_dynamics.hpp"
#include "reference/simbody_system.hpp"
#include "rtmsk/driver_lab.hpp"
#include "test_support.hpp"

using namespace rtmsk;
using namespace rtmsk::test;

namespace {

struct Sample {
    Eigen::VectorXd q, qd, qdd;
};

// A realistic state of case J: its OpenSim 4.6 IK, splined as the ID tool does.
Sample sampleOfCaseJ(const Model& model, double t) {
    const Table ik = readTable(data(kCaseJ.opensim46Ik));
    const CoordinateTrajectories traj = prepareCoordinates(model, ik, 6.0, "caseJ");
    const int n = model.getNumCoordinates();
    Sample s{Eigen::VectorXd(n), Eigen::VectorXd(n), Eigen::VectorXd(n)};
    traj.calc(model, t, s.q, s.qd, s.qdd);
    return s;
}

}  // namespace

TEST(IdIdentity, EqualsMassMatrixTimesAccelerationPlusBias) {
    const Model model = loadOsimModel(data(kCaseJ.model));
    InverseDynamicsData id(model);
    SimbodySystem sys(model);
    SimTK::State state = sys.updDefaultState();
    const int n = model.getNumCoordinates();
    double worst = 0;
    for (double t : {0.6, 0.9, 1.3}) {
        const Sample s = sampleOfCaseJ(model, t);
        Eigen::VectorXd tau;
        tau = calcInverseDynamics(model, id, s.q, s.qd, s.qdd, {});
        // Forward dynamics with gravity only gives the free acceleration.
        sys.setQ(state, s.q);
        for (int c = 0; c < n; ++c) {
            const auto& mobod = sys.getMatter().getMobilizedBody(sys.getCoordinateMobilizer(c));
            mobod.setOneU(state, SimTK::MobilizerUIndex(static_cast<int>(sys.getCoordinateQIndex(c))), s.qd[c]);
        }
        sys.updSystem().realize(state, SimTK::Stage::Acceleration);
        SimTK::Matrix M;
        sys.getMatter().calcM(state, M);
        Eigen::VectorXd udotFree(n);
        Eigen::MatrixXd Mc(n, n);
        std::vector<int> uIndex(n);
        for (int c = 0; c < n; ++c) {
            const auto& mobod = sys.getMatter().getMobilizedBody(sys.getCoordinateMobilizer(c));
            uIndex[c] = mobod.getFirstUIndex(state) + sys.getCoordinateQIndex(c);
            udotFree[c] = state.getUDot()[uIndex[c]];
        }
        for (int a = 0; a < n; ++a)
            for (int b = 0; b < n; ++b) Mc(a, b) = M(uIndex[a], uIndex[b]);
        const Eigen::VectorXd expected = Mc * (s.qdd - udotFree);
        worst = std::max(worst, (tau - expected).cwiseAbs().maxCoeff() / std::max(1.0, expected.cwiseAbs().maxCoeff()));
    }
    std::printf("ID vs M q'' + bias: worst relative difference %.2e\n", worst);
    EXPECT_LT(worst, 1e-9);
}

TEST(IdIdentity, ForceOnABodyAtRestIsJacobianTransposeTimesForce) {
    Model model = loadOsimModel(data(kCaseJ.model));
    model.gravity.setZero();
    InverseDynamicsData id(model);
    const Sample s = sampleOfCaseJ(model, 1.0);
    const int n = model.getNumCoordinates();
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
    const int calcn = model.findBody("calcn_r");
    KinematicsData kin(model);
    calcPositionKinematics(model, kin, s.q, true);
    const Eigen::Vector3d stationB(0.12, -0.02, 0.01);
    const Eigen::Vector3d pointG = kin.X_GB[calcn] * stationB;
    const Eigen::Vector3d f(35.0, 720.0, -18.0);
    AppliedLoad load;
    load.body = calcn;
    load.force = f;
    load.hasPoint = true;
    load.point = pointG;  // expressed in ground (pointFrame 0)
    Eigen::VectorXd tau;
    tau = calcInverseDynamics(model, id, s.q, zero, zero, {load});
    Eigen::Matrix3Xd J = Eigen::Matrix3Xd::Zero(3, n);
    calcStationJacobian(model, kin, calcn, pointG, J);
    const Eigen::VectorXd expected = -J.transpose() * f;
    const double err = (tau - expected).cwiseAbs().maxCoeff();
    std::printf("tau vs -J^T f: largest difference %.2e N m\n", err);
    EXPECT_LT(err, 1e-9 * f.norm());
}

TEST(JointLoads, ProjectOntoEachJointsAxesAsItsGeneralizedForces) {
    const Model model = loadOsimModel(data(kCaseJ.model));
    const IdSetup setup = readIdSetup(data("opensim-models/Pipelines/Gait2392_Simbody/subject01_Setup_InverseDynamics.xml"));
    const ExternalLoadsSpec spec = readExternalLoads(setup.externalLoadsFile);
    const ExternalLoads loads(&model, spec, readTable(spec.dataFile));
    InverseDynamicsData id(model);
    // Our recursion forms tau by this very projection, so the reference tau
    // comes from Simbody's residual forces: the joint loads are then checked
    // independently of how our tau was made.
    SimbodyInverseDynamics reference(model);
    KinematicsData kin(model);
    double worst = 0;
    for (double t : {0.55, 0.8, 1.2}) {
        const Sample s = sampleOfCaseJ(model, t);
        std::vector<AppliedLoad> applied;
        loads.calcLoads(t, applied);
        Eigen::VectorXd ours, tau;
        ours = calcInverseDynamics(model, id, s.q, s.qd, s.qdd, applied);
        reference.calcGeneralizedForces(s.q, s.qd, s.qdd, applied, tau);
        const std::vector<JointLoad>& jl = id.getJointLoads();
        calcPositionKinematics(model, kin, s.q, true);
        for (std::size_t j = 0; j < model.joints.size(); ++j)
            for (int c : model.joints[j].coordinates) {
                // Power of the joint load along coordinate c's screw (origin = joint centre).
                ASSERT_LT((kin.origin.col(c) - jl[j].centerInGround).norm(), 1e-12);
                const double projected = jl[j].forceInGround.dot(kin.linear.col(c)) + jl[j].momentInGround.dot(kin.axis.col(c));
                worst = std::max(worst, std::abs(projected - tau[c]) / std::max(1.0, std::abs(tau[c])));
            }
    }
    std::printf("joint loads projected on the joint axes vs generalized forces: worst relative %.2e\n", worst);
    EXPECT_LT(worst, 1e-9);
}

TEST(JointLoads, StaticKneeMomentIsRCrossF) {
    Model model = loadOsimModel(data(kCaseJ.model));
    model.gravity.setZero();
    InverseDynamicsData id(model);
    const Sample s = sampleOfCaseJ(model, 0.7);
    const int n = model.getNumCoordinates();
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
    KinematicsData kin(model);
    calcPositionKinematics(model, kin, s.q, false);
    const int calcn = model.findBody("calcn_r");
    AppliedLoad load;
    load.body = calcn;
    load.force = Eigen::Vector3d(-60.0, 800.0, 45.0);
    load.hasPoint = true;
    load.point = kin.X_GB[calcn] * Eigen::Vector3d(0.15, -0.01, 0.02);
    Eigen::VectorXd tau;
    tau = calcInverseDynamics(model, id, s.q, zero, zero, {load});
    const std::vector<JointLoad>& jl = id.getJointLoads();
    const JointLoad& knee = jl[model.findJoint("knee_r")];
    // The shank passes the load on unchanged: the parent applies -F, and
    // -r x F about the knee centre, r from the knee centre to the point.
    const Eigen::Vector3d r = load.point - knee.centerInGround;
    EXPECT_LT((knee.forceInGround + load.force).norm(), 1e-9);
    EXPECT_LT((knee.momentInGround + r.cross(load.force)).norm(), 1e-9);
    const int tibia = model.findBody("tibia_r");
    EXPECT_LT((knee.momentInChild - kin.X_GB[tibia].R.transpose() * knee.momentInGround).norm(), 1e-12);
    std::printf("static knee: frontal-plane (tibia x) moment %.3f N m, expected %.3f\n", knee.momentInChild.x(),
                (kin.X_GB[tibia].R.transpose() * (-r.cross(load.force))).x());
}

TEST(IdIdentity, RecursionEqualsSimbodyResidualForcesWithGroundReactions) {
    const Model model = loadOsimModel(data(kCaseJ.model));
    const IdSetup setup = readIdSetup(data("opensim-models/Pipelines/Gait2392_Simbody/subject01_Setup_InverseDynamics.xml"));
    const ExternalLoadsSpec spec = readExternalLoads(setup.externalLoadsFile);
    const ExternalLoads loads(&model, spec, readTable(spec.dataFile));
    InverseDynamicsData ours(model);
    SimbodyInverseDynamics simbody(model);
    double worst = 0;
    for (double t = 0.45; t < 1.6; t += 0.05) {
        const Sample s = sampleOfCaseJ(model, t);
        std::vector<AppliedLoad> applied;
        loads.calcLoads(t, applied);
        Eigen::VectorXd a, b;
        a = calcInverseDynamics(model, ours, s.q, s.qd, s.qdd, applied);
        simbody.calcGeneralizedForces(s.q, s.qd, s.qdd, applied, b);
        worst = std::max(worst, (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff()));
    }
    std::printf("recursive Newton-Euler vs Simbody residual forces: worst relative difference %.2e\n", worst);
    EXPECT_LT(worst, 1e-9);
}

// A plate's raw output (F and the moment about its origin) must give the same
// generalized forces as OpenSim's centre-of-pressure form (F at the COP plus
// the free torque), and the COP recovered from it must be the one in the file.
TEST(PlateLoads, RawPlateOutputEqualsCenterOfPressureForm) {
    const Model model = loadOsimModel(data(kCaseJ.model));
    const IdSetup setup = readIdSetup(data("opensim-models/Pipelines/Gait2392_Simbody/subject01_Setup_InverseDynamics.xml"));
    const ExternalLoadsSpec spec = readExternalLoads(setup.externalLoadsFile);
    const ExternalLoads loads(&model, spec, readTable(spec.dataFile));
    InverseDynamicsData id(model);
    double worstTau = 0, worstCop = 0;
    int copsChecked = 0;
    for (double t = 0.5; t < 1.6; t += 0.1) {
        const Sample s = sampleOfCaseJ(model, t);
        std::vector<AppliedLoad> copForm;
        loads.calcLoads(t, copForm);
        std::vector<AppliedLoad> plateForm;
        for (const AppliedLoad& l : copForm) {
            ASSERT_EQ(l.forceFrame, 0);
            ASSERT_EQ(l.pointFrame, 0);
            const Eigen::Vector3d origin(0.3, l.point.y(), -0.2);  // a plate origin at the floor level of the data
            const Eigen::Vector3d momentAboutOrigin = (l.point - origin).cross(l.force) + l.torque;
            plateForm.push_back(makePlateLoad(l.body, origin, l.force, momentAboutOrigin));
            if (l.force.y() > 50) {
                // The drivers' plate load (rtmsk/driver_lab.hpp), from a horizontal plate's reading at that origin.
                double load[9];
                plugins::calcPlateLoad({l.force, momentAboutOrigin, origin, Eigen::Vector3d::UnitY()}, Eigen::Matrix3d::Identity(), 20.0, load);
                // The file's torque is a free torque about the vertical: the COP comes back exactly.
                worstCop = std::max(worstCop, (Eigen::Vector3d(load + 3) - l.point).norm());
                ++copsChecked;
            }
        }
        Eigen::VectorXd a, b;
        a = calcInverseDynamics(model, id, s.q, s.qd, s.qdd, copForm);
        b = calcInverseDynamics(model, id, s.q, s.qd, s.qdd, plateForm);
        worstTau = std::max(worstTau, (a - b).cwiseAbs().maxCoeff());
    }
    std::printf("plate form vs COP form: largest tau difference %.2e, COP recovery %.2e m\n", worstTau, worstCop);
    EXPECT_LT(worstTau, 1e-9);
    EXPECT_GT(copsChecked, 5);
    EXPECT_LT(worstCop, 1e-9);
}

TEST(PlateLoads, AnUnloadedPlateReportsItsCentreAndTheWrenchStaysExact) {
    const Eigen::Vector3d center(0.1, 0, -0.3), up = Eigen::Vector3d::UnitY();
    const auto momentAbout = [](const double* load, const Eigen::Vector3d& x) -> Eigen::Vector3d {  // a value, not an expression of temporaries
        return Eigen::Vector3d(load + 6) + (Eigen::Vector3d(load + 3) - x).cross(Eigen::Vector3d(load));
    };
    const Eigen::Vector3d force(10, 600, 5), moment(-0.6 * 600, 2.0, 0.2 * 600);
    double load[9];
    plugins::calcPlateLoad({force, moment, center, up}, Eigen::Matrix3d::Identity(), 20.0, load);
    EXPECT_NEAR(load[3], center.x() + 0.2, 1e-12);
    EXPECT_NEAR(load[5], center.z() + 0.6, 1e-12);
    EXPECT_NEAR(load[6], 0, 1e-12);  // at the COP the torque is free: about the normal only
    EXPECT_NEAR(load[8], 0, 1e-12);
    EXPECT_LT((momentAbout(load, center) - moment).norm(), 1e-12);
    // Nearly unloaded, with a tiny noisy moment: the naive COP would be metres away; the centre is reported.
    const Eigen::Vector3d lightForce(0.1, 0.5, 0.0), lightMoment(0.4, 0, 0.3);
    plugins::calcPlateLoad({lightForce, lightMoment, center, up}, Eigen::Matrix3d::Identity(), 20.0, load);
    EXPECT_EQ(Eigen::Vector3d(load + 3), center);
    EXPECT_LT((momentAbout(load, center) - lightMoment).norm(), 1e-15);
}
