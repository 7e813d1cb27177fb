// Inverse dynamics against OpenSim's ID tool: case B (T1, OpenSim's own CI
// reference), case C (arm26, no loads) and case J with OpenSim 4.6.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

#include "common/error.hpp"
#include "tools/id_tool.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "test_support.hpp"

using namespace rtmsk;
using namespace rtmsk::test;

namespace {

IdResult runSetup(const std::string& setupFile, const std::string& coordinatesOverride = {}, const std::string& modelOverride = {}) {
    IdSetup s = readIdSetup(data(setupFile));
    if (!coordinatesOverride.empty()) s.coordinatesFile = data(coordinatesOverride);
    if (!modelOverride.empty()) s.modelFile = data(modelOverride);
    const Model model = loadOsimModel(s.modelFile);
    Table coordinates = readTable(s.coordinatesFile);
    if (!coordinates.header.count("inDegrees") && s.coordinatesInDegrees) coordinates.inDegrees = *s.coordinatesInDegrees;
    std::unique_ptr<ExternalLoads> loads;
    if (!s.externalLoadsFile.empty()) {
        const auto spec = readExternalLoads(s.externalLoadsFile);
        loads = std::make_unique<ExternalLoads>(&model, spec, readTable(spec.dataFile));
    }
    return runInverseDynamicsTool(model, coordinates, loads.get(), s.cutoffHz, s.timeRange, s.coordinatesFile);
}

// Per-column RMS difference from a reference over [t0, t1]; prints a table and
// returns the worst rotational (N m) and translational (N) RMS.
std::pair<double, double> compare(const char* title, const IdResult& r, const std::string& refFile, double t0, double t1) {
    const Table ref = readTable(refFile);
    std::printf("\n%s\n  %-26s %10s %10s\n", title, "generalized force", "RMS", "max");
    double worstRot = 0, worstTrans = 0;
    int compared = 0;
    for (std::size_t c = 0; c < r.labels.size(); ++c) {
        const int col = ref.findColumn(r.labels[c]);
        EXPECT_GE(col, 0) << "reference lacks " << r.labels[c];
        if (col < 0) continue;
        double sum = 0, mx = 0;
        int n = 0;
        for (int k = 0; k < r.time.size(); ++k) {
            if (r.time[k] < t0 - 1e-6 || r.time[k] > t1 + 1e-6) continue;
            const int row = nearestRow(ref.time, r.time[k], 1e-3);
            if (row < 0) continue;
            const double d = r.tau(k, static_cast<Eigen::Index>(c)) - ref.data(row, col);
            sum += d * d;
            mx = std::max(mx, std::abs(d));
            ++n;
        }
        EXPECT_GT(n, 10) << r.labels[c] << ": too few matching times";
        const double rms = std::sqrt(sum / std::max(n, 1));
        const bool force = r.labels[c].size() > 6 && r.labels[c].compare(r.labels[c].size() - 6, 6, "_force") == 0;
        (force ? worstTrans : worstRot) = std::max(force ? worstTrans : worstRot, rms);
        std::printf("  %-26s %8.4f %-3s %8.4f %-3s (%d frames)\n", r.labels[c].c_str(), rms, force ? "N" : "Nm", mx, force ? "N" : "Nm", n);
        ++compared;
    }
    EXPECT_EQ(compared, static_cast<int>(r.labels.size()));
    std::printf("  worst RMS: %.4f N m (rotational), %.4f N (translational)\n", worstRot, worstTrans);
    return {worstRot, worstTrans};
}

}  // namespace

TEST(IdCaseB, MatchesOpenSimCIReference) {
    const IdResult r = runSetup("opensim-core/Applications/ID/tests/resources/subject01_Setup_InverseDynamics.xml");
    const auto [rot, trans] =
        compare("case B vs std_subject01_InverseDynamics.sto, 0.5-1.6 s", r,
                data("opensim-core/Applications/ID/tests/resources/std_subject01_InverseDynamics.sto"), 0.5, 1.6);
    // OpenSim's CI tolerance for this reference is 2.0. It was made long ago from a
    // coordinates file whose time stamps differ in the 7th digit (its padded
    // times are 0.39999934, ...), and current OpenSim is not bit-identical to it;
    // rtmsk is bit-identical to OpenSim 4.6 on case J below. The translational
    // residuals, which depend only on the kinematics, the masses and the GRF,
    // match to rounding here too.
    EXPECT_LT(rot, 2.0);
    EXPECT_LT(trans, 0.01);
}

TEST(IdCaseC, Arm26MatchesOpenSimCIReference) {
    const IdResult r = runSetup("opensim-core/Applications/ID/tests/resources/arm26_Setup_InverseDynamics.xml");
    const auto [rot, trans] = compare("case C (arm26) vs std_arm26_InverseDynamics.sto", r,
                                      data("opensim-core/Applications/ID/tests/resources/std_arm26_InverseDynamics.sto"), 0.0, 1.0);
    EXPECT_LT(rot, 0.01);
    EXPECT_LT(trans, 0.01);
}

TEST(IdCaseJ, MatchesOpenSim46OnItsOwnIk) {
    const IdResult r = runSetup("opensim-models/Pipelines/Gait2392_Simbody/subject01_Setup_InverseDynamics.xml",
                                "opensim46/caseJ/subject01_walk1_ik.mot",
                                "opensim-models/Pipelines/Gait2392_Simbody/OutputReference/subject01_simbody.osim");
    const auto [rot, trans] = compare("case J vs OpenSim 4.6 subject01_walk1_id.sto", r, data("opensim46/caseJ/subject01_walk1_id.sto"), 0.0, 10.0);
    EXPECT_EQ(r.time.size(), 76);
    // Same padding, resampling at 0.016 s, filter and splines as OpenSim 4.6: the
    // file agrees to its 8 printed digits, so the tolerance is far below the 0.5 asked.
    EXPECT_LT(rot, 1e-3);
    EXPECT_LT(trans, 1e-3);
}

// What rtmsk id writes: the generalized forces in the column order OpenSim
// 4.6 wrote for the same case, and the joint loads consistent with them.
TEST(IdCaseJ, ColumnsInOpenSimsOrderAndJointLoadsAgreeWithThem) {
    const std::string modelFile = "opensim-models/Pipelines/Gait2392_Simbody/OutputReference/subject01_simbody.osim";
    const IdResult r = runSetup("opensim-models/Pipelines/Gait2392_Simbody/subject01_Setup_InverseDynamics.xml",
                                "opensim46/caseJ/subject01_walk1_ik.mot", modelFile);
    const Model model = loadOsimModel(data(modelFile));
    const Table ours = makeGeneralizedForcesTable(model, r);
    const Table ref = readTable(data("opensim46/caseJ/subject01_walk1_id.sto"));
    EXPECT_EQ(ours.labels, ref.labels) << "the columns as OpenSim orders them";

    const Table loads = makeJointLoadsTable(model, r, makeJointLoadScale(model, "none", 0));
    ASSERT_EQ(loads.labels.size(), static_cast<std::size_t>(kJointLoadValues) * model.joints.size());
    EXPECT_GE(loads.findColumn("knee_r_on_tibia_r_in_tibia_r_mx"), 0) << "the knee adduction moment";
    // The pelvis translates along ground's axes: the root joint's force in its
    // parent (ground) frame is the pelvis residual force, column for column.
    double worstRoot = 0, worstRotation = 0;
    for (Eigen::Index f = 0; f < loads.time.size(); ++f) {
        for (const char* a : {"x", "y", "z"})
            worstRoot = std::max(worstRoot, std::abs(loads.data(f, loads.findColumn(std::string("ground_pelvis_on_pelvis_in_ground_f") + a)) -
                                                     ours.data(f, ours.findColumn(std::string("pelvis_t") + a + "_force"))));
        // The same load in the child's and in the parent's frame: the same magnitudes.
        for (std::size_t j = 0; j < model.joints.size(); ++j)
            for (int part : {0, 3}) {
                const Eigen::Index c = static_cast<Eigen::Index>(j) * kJointLoadValues + part;
                const double child = loads.data.row(f).segment<3>(c).norm(), parent = loads.data.row(f).segment<3>(c + 6).norm();
                worstRotation = std::max(worstRotation, std::abs(child - parent) / std::max(1.0, child));
            }
    }
    std::printf("root joint force vs pelvis residual forces: worst %.2e N; child vs parent frame magnitudes: worst relative %.2e\n",
                worstRoot, worstRotation);
    EXPECT_LT(worstRoot, 1e-9);
    EXPECT_LT(worstRotation, 1e-12);
    // Normalised by body mass: every force and moment divided by it, the centres untouched.
    double mass = 0;
    for (const Body& b : model.bodies) mass += b.mass;
    const Table perKg = makeJointLoadsTable(model, r, makeJointLoadScale(model, "mass", 0));
    const Table perKgM = makeJointLoadsTable(model, r, makeJointLoadScale(model, "mass-height", 1.8));
    const int kam = loads.findColumn("knee_r_on_tibia_r_in_tibia_r_mx"), px = loads.findColumn("knee_r_on_tibia_r_in_ground_px");
    const int fy = loads.findColumn("knee_r_on_tibia_r_in_tibia_r_fy");
    EXPECT_NEAR(perKg.data(40, kam), loads.data(40, kam) / mass, 1e-12);
    EXPECT_NEAR(perKg.data(40, fy), loads.data(40, fy) / mass, 1e-12);
    EXPECT_NEAR(perKgM.data(40, kam), loads.data(40, kam) / (mass * 1.8), 1e-12);
    EXPECT_NEAR(perKgM.data(40, fy), loads.data(40, fy) / mass, 1e-12);
    EXPECT_DOUBLE_EQ(perKgM.data(40, px), loads.data(40, px));
    EXPECT_THROW(makeJointLoadScale(model, "mass-height", 0), Error);
    EXPECT_THROW(makeJointLoadScale(model, "weight", 0), Error);
}
