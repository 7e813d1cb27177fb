// Joint reactions against references nobody here wrote: OpenSim's own
// JointReaction outputs (case T, verified by OpenSim's CI; case U, the
// OpenSim 4.2 tutorial), Simbody's calcMobilizerReactionForces on the same
// state and forces, and identities: the mass matrix against inverse
// dynamics, a path's tension loads against its moment arms, the reaction's
// projection on a joint's axes against the generalized forces applied there.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "algorithm/joint_reaction.hpp"
#include "common/error.hpp"
#include "multibody/geometry_path.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "reference/simbody_joint_reaction.hpp"
#include "tools/analyze_states.hpp"
#include "tools/joint_reaction_tool.hpp"
#include "tools/so_tool.hpp"
#include "test_support.hpp"
#include "trial/joint_reactions.hpp"

using namespace rtmsk;
using namespace rtmsk::test;
namespace fs = std::filesystem;

namespace {

const std::string kCaseT = "opensim-core/Applications/Analyze/tests/resources/";
const std::string kCaseU = "opensim-models/Tutorials/Estimating_Joint_Reaction_Loads/";

// Per column of `reference`: the RMS difference of ours at the same times
// (each reference row to our row at its time: OpenSim records a states
// file's repeated last state once, a coordinates file's twice).
struct ColumnDifference {
    std::string label;
    double rms = 0, peak = 0;
};
std::vector<ColumnDifference> compareTables(const Table& ours, const Table& reference) {
    EXPECT_EQ(ours.labels, reference.labels);
    std::vector<Eigen::Index> match;
    for (Eigen::Index r = 0, o = 0; r < reference.time.size(); ++r) {
        while (o + 1 < ours.time.size() && ours.time[o] < reference.time[r] - 1e-6) ++o;
        EXPECT_NEAR(ours.time[o], reference.time[r], 1e-6) << "no row of ours at " << reference.time[r] << " s";
        match.push_back(o);
    }
    EXPECT_LE(ours.time.size() - reference.time.size(), 1) << "more rows than OpenSim's beyond a repeated last state";
    std::vector<ColumnDifference> out;
    for (std::size_t k = 0; k < reference.labels.size(); ++k) {
        const int col = ours.findColumn(reference.labels[k]);
        if (col < 0) continue;
        ColumnDifference d{reference.labels[k]};
        for (Eigen::Index r = 0; r < reference.time.size(); ++r) {
            d.rms += std::pow(ours.data(match[static_cast<std::size_t>(r)], col) - reference.data(r, static_cast<Eigen::Index>(k)), 2);
            d.peak = std::max(d.peak, std::abs(reference.data(r, static_cast<Eigen::Index>(k))));
        }
        d.rms = std::sqrt(d.rms / static_cast<double>(reference.time.size()));
        out.push_back(d);
    }
    return out;
}

JointReactionSetup caseUSetup(const std::string& forces) {
    JointReactionSetup s = readJointReactionSetup(data(kCaseU + "setup_JointReaction.xml"));
    s.modelFile = data(kCaseU + "subject01_simbody_adjusted_StaticOp.osim");  // the setup names a model its folder lacks
    s.forcesFile = forces;
    return s;
}

}  // namespace

// Case T (T1): OpenSim's four JointReaction setups, unmodified, against the
// standards its CI checks them against, to its tolerance (1e-5 RMS per column).
TEST(JointReactionCaseT, SinglePinAndDoublePendulumMatchOpenSimsStandards) {
    const std::pair<const char*, const char*> cases[] = {
        {"SinglePin_Setup_JointReaction.xml", "std_SinglePin_JointReaction_ReactionLoads.sto"},
        {"SinglePin_Setup_JointReaction_FrameKeyword.xml", "std_SinglePin_JointReaction_ReactionLoads_FrameKeyword.sto"},
        {"DoublePendulum3D_Setup_JointReaction.xml", "std_DoublePendulum3D_JointReaction_ReactionLoads.sto"},
        {"DoublePendulum3D_Setup_JointReaction_FrameKeyword.xml", "std_DoublePendulum3D_JointReaction_ReactionLoads_FrameKeyword.sto"},
    };
    for (const auto& [setupFile, standard] : cases) {
        const JointReactionSetup setup = readJointReactionSetup(data(kCaseT + setupFile));
        const JointReactionToolRun run = runJointReactionTool(setup);
        const Table reference = readTable(data(kCaseT + standard));
        double worst = 0;
        for (const ColumnDifference& d : compareTables(makeJointReactionTable(run.result), reference)) {
            EXPECT_LT(d.rms, 1e-5) << setupFile << " " << d.label;
            worst = std::max(worst, d.rms);
        }
        std::printf("%s: %zu columns, worst RMS against OpenSim's standard %.2e (tolerance 1e-5)\n", setupFile, reference.labels.size(), worst);
    }
}

// Case U (OpenSim 4.2's tutorial, gait2392 walking): given the reference's
// own static optimisation forces, the hip reaction within 1 % of the peak
// resultant (RMS per component) and the free joint's below 1 N; end to end
// with rtmsk's own static optimisation, within 5 %, beside how far the two
// static optimisations are apart.
TEST(JointReactionCaseU, HipReactionMatchesTheTutorialGivenItsForcesAndEndToEnd) {
    const Table reference = readTable(data(kCaseU + "OutputReference/ResultsStaticOptimization/subject01_JointReaction_ReactionLoads.sto"));
    double peakResultant = 0;
    for (Eigen::Index r = 0; r < reference.time.size(); ++r)
        peakResultant = std::max(peakResultant, Eigen::Vector3d(reference.data(r, reference.findColumn("hip_r_on_femur_r_in_femur_r_fx")),
                                                                reference.data(r, reference.findColumn("hip_r_on_femur_r_in_femur_r_fy")),
                                                                reference.data(r, reference.findColumn("hip_r_on_femur_r_in_femur_r_fz")))
                                                    .norm());
    EXPECT_GT(peakResultant, 2000);  // the tutorial's "near 2.7 kN"
    const auto check = [&](const JointReactionToolRun& run, double fraction, const char* what) {
        double worstHip = 0, worstFree = 0;
        for (const ColumnDifference& d : compareTables(makeJointReactionTable(run.result), reference)) {
            if (d.label.rfind("hip_r", 0) == 0 && d.label.find("_p") == std::string::npos) {
                EXPECT_LT(d.rms, fraction * peakResultant) << what << " " << d.label;
                worstHip = std::max(worstHip, d.rms);
            }
        }
        ASSERT_EQ(run.result.labels.front(), "ground_pelvis_on_pelvis_in_ground_fx");
        for (Eigen::Index r = 0; r < run.result.time.size(); ++r)
            worstFree = std::max({worstFree, run.result.loads.block<1, 3>(r, 0).norm(), run.result.loads.block<1, 3>(r, 3).norm()});
        EXPECT_LT(worstFree, 1.0) << what;
        std::printf("case U, %s: hip components' worst RMS %.3f N (%.4f %% of the %.0f N peak resultant; tolerance %.0f %%); free joint at most %.2e\n",
                    what, worstHip, 100 * worstHip / peakResultant, peakResultant, 100 * fraction, worstFree);
    };
    check(runJointReactionTool(caseUSetup(data(kCaseU + "OutputReference/ResultsStaticOptimization/subject01_StaticOptimization_force.sto"))), 0.01,
          "the reference's forces");

    // End to end: rtmsk so on the tutorial's SO setup, then the joint reactions on its forces.
    const fs::path dir = fs::temp_directory_path() / ("rtmsk_jr_caseU_" + std::to_string(getpid()));
    fs::remove_all(dir);
    StaticOptimizationSetup so = readStaticOptimizationSetup(data(kCaseU + "setup_static_optimization.xml"));
    so.modelFile = data(kCaseU + "subject01_simbody_adjusted_StaticOp.osim");
    so.resultsDirectory = dir.string();
    const SoToolRun soRun = runSoTool(so);
    writeSoOutputs(soRun, so);
    double worstForce = 0;
    std::string worstMuscle;
    for (const ColumnDifference& d : compareTables(makeStaticOptimizationTable(soRun.result, true),
                                                   readTable(data(kCaseU + "OutputReference/ResultsStaticOptimization/subject01_StaticOptimization_force.sto"))))
        if (d.rms > worstForce) worstForce = d.rms, worstMuscle = d.label;
    std::printf("case U: rtmsk so against the tutorial's forces: worst RMS %.2f N (%s)\n", worstForce, worstMuscle.c_str());
    check(runJointReactionTool(caseUSetup((dir / (so.toolName + "_StaticOptimization_force.sto")).string())), 0.05, "rtmsk's own forces");
    fs::remove_all(dir);
}

// Simbody, given the same body loads and generalized forces, integrates
// nothing but realizes the same accelerations and reports the same mobilizer
// reactions: on case U's frames, every joint, to 1e-9 of the loads' size.
TEST(JointReactionIdentities, EqualSimbodysMobilizerReactionsOnTheSameForces) {
    const JointReactionSetup setup = caseUSetup(data(kCaseU + "OutputReference/ResultsStaticOptimization/subject01_StaticOptimization_force.sto"));
    const Model model = loadOsimModel(setup.modelFile);
    const AnalyzeStates states = prepareAnalyzeStates(model, setup);
    const Table forces = readTable(setup.forcesFile);
    std::vector<Actuator> actuators = collectActuators(model, setup.forceSetFiles, nullptr);
    const JointReactionProblem problem(model, actuators, bindJointReactions(model, {"ALL"}, {"child"}, {"ground"}, nullptr));
    JointReactionData data(problem);
    SimbodyJointReaction simbody(model);
    std::vector<SimbodyReaction> reference;
    Eigen::VectorXd simbodyQddot;
    Eigen::VectorXd muscles(static_cast<Eigen::Index>(model.muscles.size())), actuatorForces(static_cast<Eigen::Index>(actuators.size()));
    double worst = 0, scale = 0, worstQddot = 0;
    for (Eigen::Index r = 0; r < states.time.size(); r += 10) {
        const int row = static_cast<int>(r);  // the forces file has the frames' rows
        for (std::size_t m = 0; m < model.muscles.size(); ++m) muscles[static_cast<Eigen::Index>(m)] = forces.data(row, forces.findColumn(model.muscles[m].name));
        for (std::size_t a = 0; a < actuators.size(); ++a) actuatorForces[static_cast<Eigen::Index>(a)] = forces.data(row, forces.findColumn(actuators[a].name));
        const Eigen::VectorXd q = states.q.row(r).transpose(), qd = states.qd.row(r).transpose();
        calcJointReactions(problem, data, q, qd, muscles, actuatorForces, {});
        simbody.calcReactions(q, qd, data.getBodyLoads(), data.getMobilityForces(), reference, simbodyQddot);
        worstQddot = std::max(worstQddot, (simbodyQddot - data.getAccelerations()).cwiseAbs().maxCoeff());
        for (std::size_t j = 0; j < model.joints.size(); ++j) {
            const JointLoad& ours = data.getJointLoads()[j];
            scale = std::max(scale, reference[j].force.norm());
            worst = std::max({worst, (ours.forceInGround - reference[j].force).norm(), (ours.momentInGround - reference[j].moment).norm(),
                              (ours.centerInGround - reference[j].center).norm()});
        }
    }
    std::printf("against Simbody's calcMobilizerReactionForces: worst %.2e (loads up to %.0f N), accelerations %.2e\n", worst, scale, worstQddot);
    EXPECT_LT(worst, 1e-9 * scale);
    EXPECT_LT(worstQddot, 1e-8);
}

// M q'' = ID(q, 0, q'') - ID(q, 0, 0): the mass matrix from composite
// inertias against the recursion, for random accelerations on gait2392.
TEST(JointReactionIdentities, MassMatrixEqualsInverseDynamicsColumns) {
    const Model model = loadOsimModel(data(kCaseU + "subject01_simbody_adjusted_StaticOp.osim"));
    const int nq = model.getNumCoordinates();
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    InverseDynamicsData id(model);
    MassMatrixData mass;
    Eigen::MatrixXd M;
    double worst = 0, scale = 0;
    for (int trial = 0; trial < 20; ++trial) {
        Eigen::VectorXd q = model.getDefaultQ(), qdd(nq), zero = Eigen::VectorXd::Zero(nq);
        for (int c = 0; c < nq; ++c) q[c] += 0.3 * u(rng), qdd[c] = 5 * u(rng);
        const Eigen::VectorXd gravityOnly = calcInverseDynamics(model, id, q, zero, zero, {});
        const Eigen::VectorXd withAcceleration = calcInverseDynamics(model, id, q, zero, qdd, {});
        calcMassMatrix(model, id.getKinematics(), mass, M);
        const Eigen::VectorXd expected = withAcceleration - gravityOnly;
        worst = std::max(worst, (M * qdd - expected).cwiseAbs().maxCoeff());
        scale = std::max(scale, expected.cwiseAbs().maxCoeff());
        EXPECT_LT((M - M.transpose()).cwiseAbs().maxCoeff(), 1e-12);
        EXPECT_GT(Eigen::LLT<Eigen::MatrixXd>(M).info() == Eigen::Success, 0);
    }
    std::printf("M q'' against ID: worst %.2e of %.1f\n", worst, scale);
    EXPECT_LT(worst, 1e-10 * scale);
}

// Every muscle's tension loads (point forces where the path changes body,
// and a moving point's generalized force) transmit exactly tension x the
// moment arms: ID(q, 0, 0) without them minus with them.
TEST(JointReactionIdentities, PathTensionLoadsTransmitTensionTimesMomentArms) {
    const Model model = loadOsimModel(data(kCaseU + "subject01_simbody_adjusted_StaticOp.osim"));
    const int nq = model.getNumCoordinates();
    InverseDynamicsData id(model);
    KinematicsData kin(model);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-0.3, 0.3);
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(nq);
    double worst = 0;
    int moving = 0;
    for (int trial = 0; trial < 5; ++trial) {
        Eigen::VectorXd q = model.getDefaultQ();
        for (int c = 0; c < nq; ++c) q[c] += u(rng);
        calcPositionKinematics(model, kin, q, true);
        const Eigen::VectorXd none = calcInverseDynamics(model, id, q, zero, zero, {});
        for (const Muscle& m : model.muscles) {
            const GeometryPath& path = model.paths[static_cast<std::size_t>(m.path)];
            std::vector<AppliedLoad> loads;
            Eigen::VectorXd mobility = Eigen::VectorXd::Zero(nq), momentArms(nq);
            addPathTensionLoads(model, path, kin, q, 100.0, loads, mobility);
            calcPathLengthAndMomentArms(model, path, kin, q, momentArms);
            moving += mobility.cwiseAbs().maxCoeff() > 0 ? 1 : 0;
            const Eigen::VectorXd transmitted = none - calcInverseDynamics(model, id, q, zero, zero, loads) + mobility;
            worst = std::max(worst, (transmitted - 100.0 * momentArms).cwiseAbs().maxCoeff());
        }
    }
    std::printf("tension loads against tension x moment arms: worst %.2e N m (%d paths with moving points)\n", worst, moving);
    EXPECT_LT(worst, 1e-9);
    EXPECT_GT(moving, 0);  // gait2392's knee extensors move with the knee
}

// The reaction's power along a joint's own axes is the generalized force
// applied through that joint (S^T F = tau_applied): with nothing applied at
// the hip, the hip reaction's projection on its three axes is zero.
TEST(JointReactionIdentities, ProjectionOnTheJointsAxesIsTheForceAppliedThere) {
    const JointReactionSetup setup = caseUSetup(data(kCaseU + "OutputReference/ResultsStaticOptimization/subject01_StaticOptimization_force.sto"));
    const JointReactionToolRun run = runJointReactionTool(setup);
    const Model& model = run.model;
    const AnalyzeStates states = prepareAnalyzeStates(model, setup);
    const JointReactionProblem problem(model, collectActuators(model, setup.forceSetFiles, nullptr),
                                       bindJointReactions(model, {"ALL"}, {"child"}, {"ground"}, nullptr));
    JointReactionData data(problem);
    const Table forces = readTable(setup.forcesFile);
    Eigen::VectorXd muscles(static_cast<Eigen::Index>(model.muscles.size())), actuatorForces(static_cast<Eigen::Index>(problem.getActuators().size()));
    double worst = 0, largest = 0;
    for (Eigen::Index r = 0; r < states.time.size(); r += 15) {
        for (std::size_t m = 0; m < model.muscles.size(); ++m) muscles[static_cast<Eigen::Index>(m)] = forces.data(r, forces.findColumn(model.muscles[m].name));
        for (std::size_t a = 0; a < problem.getActuators().size(); ++a)
            actuatorForces[static_cast<Eigen::Index>(a)] = forces.data(r, forces.findColumn(problem.getActuators()[a].name));
        calcJointReactions(problem, data, states.q.row(r).transpose(), states.qd.row(r).transpose(), muscles, actuatorForces, {});
        KinematicsData kin(model);
        calcPositionKinematics(model, kin, states.q.row(r).transpose(), true);
        for (std::size_t j = 0; j < model.joints.size(); ++j) {
            const JointLoad& load = data.getJointLoads()[j];
            largest = std::max(largest, load.forceInGround.norm());
            for (int c : model.joints[j].coordinates) {
                const double power = load.forceInGround.dot(kin.linear.col(c)) + load.momentInGround.dot(kin.axis.col(c));
                worst = std::max(worst, std::abs(power - data.getMobilityForces()[c]));
            }
        }
    }
    std::printf("S^T F against the generalized forces applied through each joint: worst %.2e (reactions up to %.0f N)\n", worst, largest);
    EXPECT_LT(worst, 1e-8 * largest);
}

// Knee contact (Winby et al. 2009): on the tutorial's frames and forces,
// each knee's medial and lateral forces sum to the reaction's compressive
// component, and as two forces at the condyles they give the reaction's
// frontal moment about the knee centre, both to round-off; the reaction is
// taken independently from the analysis' report of the knee on the tibia in
// the tibia's frame. The right knee's lateral side is the tibia's +z, the
// left's -z. No more is claimed: no implant data is here to check the
// split's accuracy.
TEST(KneeContact, CompartmentsSumToTheAxialReactionAndBalanceItsFrontalMoment) {
    const JointReactionSetup setup = caseUSetup(data(kCaseU + "OutputReference/ResultsStaticOptimization/subject01_StaticOptimization_force.sto"));
    const Model model = loadOsimModel(setup.modelFile);
    const AnalyzeStates states = prepareAnalyzeStates(model, setup);
    const std::vector<KneeContactSpec> knees = bindKneeContacts(model, {"knee_r", "knee_l"}, 0.04);
    ASSERT_EQ(knees.size(), 2u);
    EXPECT_EQ(knees[0].lateralSign, 1.0);
    EXPECT_EQ(knees[1].lateralSign, -1.0);
    const JointReactionProblem problem(model, collectActuators(model, setup.forceSetFiles, nullptr),
                                       bindJointReactions(model, {"knee_r", "knee_l"}, {"child"}, {"child"}, nullptr));
    ASSERT_EQ(problem.getReactionNames(), (std::vector<std::string>{"knee_r_on_tibia_r_in_tibia_r", "knee_l_on_tibia_l_in_tibia_l"}));
    JointReactionData jr(problem);
    const Table forces = readTable(setup.forcesFile);
    Eigen::VectorXd muscles(static_cast<Eigen::Index>(model.muscles.size())), actuatorForces(static_cast<Eigen::Index>(problem.getActuators().size()));
    double worstSum = 0, worstMoment = 0, peak = 0;
    for (Eigen::Index r = 0; r < states.time.size(); r += 5) {
        for (std::size_t m = 0; m < model.muscles.size(); ++m) muscles[static_cast<Eigen::Index>(m)] = forces.data(r, forces.findColumn(model.muscles[m].name));
        for (std::size_t a = 0; a < problem.getActuators().size(); ++a)
            actuatorForces[static_cast<Eigen::Index>(a)] = forces.data(r, forces.findColumn(problem.getActuators()[a].name));
        const std::vector<ReactionLoad>& reactions =
            calcJointReactions(problem, jr, states.q.row(r).transpose(), states.qd.row(r).transpose(), muscles, actuatorForces, {});
        for (std::size_t k = 0; k < knees.size(); ++k) {
            const KneeContact c = calcKneeContact(knees[k], jr.getJointLoads()[static_cast<std::size_t>(knees[k].joint)],
                                                  jr.getPoses()[static_cast<std::size_t>(knees[k].tibia)]);
            const ReactionLoad& knee = reactions[k];  // on the tibia, in its frame, at the knee centre
            peak = std::max(peak, knee.force.norm());
            worstSum = std::max(worstSum, std::abs(c.medial + c.lateral - (-knee.force.y())));
            // The two contact forces push the tibia down its axis at the condyles, centre +- d/2 along z.
            const Eigen::Vector3d lateralPoint(0, 0, knees[k].lateralSign * 0.02), medialPoint = -lateralPoint;
            const Eigen::Vector3d moment = lateralPoint.cross(Eigen::Vector3d(0, -c.lateral, 0)) + medialPoint.cross(Eigen::Vector3d(0, -c.medial, 0));
            worstMoment = std::max(worstMoment, std::abs(moment.x() - knee.moment.x()));
        }
    }
    std::printf("knee contact: medial + lateral against the axial reaction: worst %.2e N; frontal moment balance: worst %.2e N m (reactions up to %.0f N)\n",
                worstSum, worstMoment, peak);
    EXPECT_GT(peak, 1000);
    EXPECT_LT(worstSum, 1e-9 * peak);
    EXPECT_LT(worstMoment, 1e-10 * peak);
    try {
        bindKneeContacts(model, {"knee"}, 0.04);
        ADD_FAILURE() << "a joint the model lacks was accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("'knee' is not a joint of"), std::string::npos) << e.what();
    }
    try {
        bindKneeContacts(model, {"back"}, 0.04);
        ADD_FAILURE() << "a joint on the mid-line was accepted as a knee";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("mid-line"), std::string::npos) << e.what();
    }
}

// A forces file that lacks actuators names each of them; its other columns
// are said and never applied; a NaN cell names its file and line; frames
// outside its time range name both ranges; a forces_file that is not there
// names the setup's element and --forces.
TEST(BadJointReaction, ForcesFilesAreRefusedByNameAndLine) {
    const std::string reference = data(kCaseU + "OutputReference/ResultsStaticOptimization/subject01_StaticOptimization_force.sto");
    const fs::path dir = fs::temp_directory_path() / ("rtmsk_jr_bad_" + std::to_string(getpid()));
    fs::create_directories(dir);
    const std::string text = readText(reference);
    const auto errorOf = [](const JointReactionSetup& s) {
        try {
            runJointReactionTool(s);
        } catch (const Error& e) {
            return std::string(e.what());
        }
        return std::string("(no error)");
    };
    // Two muscle columns renamed: both named.
    std::string renamed = text;
    for (const char* m : {"glut_med1_r\t", "psoas_l\t"}) renamed.replace(renamed.find(m), std::string(m).size(), std::string("x_") + m);
    std::ofstream(dir / "renamed.sto") << renamed;
    const std::string missing = errorOf(caseUSetup((dir / "renamed.sto").string()));
    EXPECT_NE(missing.find("has no column for 2 of the 98 actuators the joint reactions apply: glut_med1_r, psoas_l"), std::string::npos) << missing;
    // A NaN cell.
    std::string nan = text;
    const auto row = nan.find('\n', nan.find("endheader") + 10) + 1;
    const auto cell = nan.find('\t', row) + 1;
    nan.replace(cell, nan.find('\t', cell) - cell, "NaN");
    std::ofstream(dir / "nan.sto") << nan;
    const std::string nanError = errorOf(caseUSetup((dir / "nan.sto").string()));
    EXPECT_NE(nanError.find((dir / "nan.sto").string() + ":"), std::string::npos) << nanError;
    EXPECT_NE(nanError.find("NaN"), std::string::npos) << nanError;
    // Frames the forces do not cover: the file's first 20 rows (0.5 to 0.69 s) cut.
    std::string cropped = text;
    const auto firstRow = cropped.find('\n', cropped.find("endheader") + 10) + 1;
    auto cut = firstRow;
    for (int k = 0; k < 20; ++k) cut = cropped.find('\n', cut) + 1;
    cropped.erase(firstRow, cut - firstRow);
    std::ofstream(dir / "cropped.sto") << cropped;
    const std::string range = errorOf(caseUSetup((dir / "cropped.sto").string()));
    EXPECT_NE(range.find("the forces cover 0.7 to 1.999 s, but the joint reactions' frames run from 0.5 to 1.999 s"), std::string::npos) << range;
    // The setup's own forces_file (the tutorial's, in a folder it does not ship).
    JointReactionSetup shipped = readJointReactionSetup(data(kCaseU + "setup_JointReaction.xml"));
    shipped.modelFile = data(kCaseU + "subject01_simbody_adjusted_StaticOp.osim");
    const std::string absent = errorOf(shipped);
    EXPECT_NE(absent.find("<forces_file>"), std::string::npos) << absent;
    EXPECT_NE(absent.find("--forces"), std::string::npos) << absent;
    // The extra columns (the external loads OpenSim records) are said.
    const JointReactionToolRun ok = runJointReactionTool(caseUSetup(reference));
    std::string notes;
    for (const std::string& n : ok.notes) notes += n + "\n";
    EXPECT_NE(notes.find("18 of its columns are no actuator of the model and are ignored"), std::string::npos) << notes;
    fs::remove_all(dir);
}
