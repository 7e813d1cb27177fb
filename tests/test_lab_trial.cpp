// C3D everywhere: `rtmsk convert` against OpenSim's CI-verified conversions
// of walking2.c3d and walking5.c3d, the foot each load acts on against the
// ExternalLoads OpenSim's own pipelines ship (gait2392, Rajagopal running),
// and `rtmsk ik --c3d` / `rtmsk id --c3d` against the same tools on the
// converted files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>

#include "cases.hpp"
#include "common/error.hpp"
#include "io/c3d_io.hpp"
#include "io/table_io.hpp"
#include "io/trc_io.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "parsers/setup/external_loads_setup.hpp"
#include "test_support.hpp"
#include "trial/lab_trial.hpp"

namespace rtmsk {
namespace {

namespace fs = std::filesystem;
const std::string kShared = "opensim-core/OpenSim/Tests/shared/";
const std::string kStd = "opensim-core/OpenSim/Common/Test/std_";
const std::string kRajagopal = "opensim-models/Models/Rajagopal/Rajagopal2016.osim";

std::string exe() { return RTMSK_EXE; }

fs::path freshDir(const std::string& name) {
    const fs::path d = fs::temp_directory_path() / ("rtmsk_lab_" + std::to_string(getpid()) + "_" + name);
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

int nearestRow(const Eigen::VectorXd& time, double t) {
    Eigen::Index best = 0;
    (time.array() - t).abs().minCoeff(&best);
    return static_cast<int>(best);
}

// rtmsk convert in the lab's axes against OpenSim's conversions: markers to
// the reference's 5 significant digits (as test_c3d), every plate value of
// std_cop_*_grfs.sto (centre of pressure and free moment, in mm and N mm) to
// 1e-6 plus half the last of the 8 decimals our .mot holds in N, m and N m
// (5e-6 in mm and N mm), and an ExternalLoads our reader takes.
TEST(Convert, WritesWhatOpenSimsC3dReaderGives) {
    for (const char* name : {"walking2", "walking5"}) {
        const fs::path dir = freshDir(std::string("convert_") + name);
        const test::CommandOutput o =
            test::runCommand(exe() + " convert " + test::data(kShared + name + ".c3d") + " --out-dir " + dir.string() + " --bodies calcn_r,calcn_l");
        ASSERT_EQ(o.exitCode, 0) << o.text;
        const MarkerTrajectories ours = readTrc((dir / (std::string(name) + ".trc")).string());
        const MarkerTrajectories ref = readTrc(test::data(kStd + name + "_markers.trc"));
        ASSERT_EQ(ours.names, ref.names);
        double worstMarker = 0;
        for (int r = 0; r < ref.getNumFrames(); ++r) {
            const int f = nearestRow(ours.time, ref.time[r]);
            ASSERT_NEAR(ours.time[f], ref.time[r], 1e-9);
            for (Eigen::Index k = 0; k < ref.xyz.cols(); ++k) {
                ASSERT_EQ(std::isnan(ours.xyz(f, k)), std::isnan(ref.xyz(r, k))) << name << " row " << r << " column " << k;
                if (!std::isnan(ours.xyz(f, k))) worstMarker = std::max(worstMarker, std::abs(ours.xyz(f, k) - ref.xyz(r, k)));
            }
        }
        const Table grf = readTable((dir / (std::string(name) + "_grf.mot")).string());
        const Table cop = readTable(test::data("opensim-core/OpenSim/Common/Test/std_cop_" + std::string(name) + "_grfs.sto"));
        double worstPlate = 0;
        for (int r = 0; r < cop.time.size(); ++r) {
            const int s = nearestRow(grf.time, cop.time[r]);
            ASSERT_NEAR(grf.time[s], cop.time[r], 1e-9);
            for (int p = 1; p <= 2; ++p)
                for (int a = 0; a < 3; ++a) {
                    const std::string n = std::to_string(p), axis = std::string(1, static_cast<char>('x' + a)), k = std::to_string(a + 1);
                    const auto ours = [&](const std::string& label) { return grf.data(s, grf.requireColumn(n + "_ground_" + label + axis, "ours")); };
                    const auto theirs = [&](const std::string& label) { return cop.data(r, cop.requireColumn(label + n + "_" + k, "std")); };
                    worstPlate = std::max(worstPlate, std::abs(ours("force_v") - theirs("f")));
                    worstPlate = std::max(worstPlate, std::abs(1e3 * ours("force_p") - theirs("p")));
                    worstPlate = std::max(worstPlate, std::abs(1e3 * ours("torque_") - theirs("m")));
                }
        }
        std::printf("%s: markers worst %.2e m (limit 5.2e-5: the reference's 5 digits), plates worst %.2e (N, mm, N mm; limit 6e-6)\n", name,
                    worstMarker, worstPlate);
        EXPECT_LT(worstMarker, 0.5e-4 + 2e-7);
        EXPECT_LT(worstPlate, 1e-6 + 5e-6);
        const ExternalLoadsSpec xml = readExternalLoads((dir / (std::string(name) + "_external_loads.xml")).string());
        ASSERT_EQ(xml.forces.size(), 2u);
        EXPECT_EQ(xml.forces[0].appliedToBody, "calcn_r");
        EXPECT_EQ(xml.forces[1].forceIdentifier, "2_ground_force_v");
        EXPECT_EQ(fs::path(xml.dataFile), dir / (std::string(name) + "_grf.mot"));
    }
}

// --axes x,z,-y: the model's x, y, z are the lab's x, z, -y, for markers and loads.
TEST(Convert, AxesTurnTheLabIntoTheModel) {
    const fs::path lab = freshDir("axes_lab"), model = freshDir("axes_model");
    const std::string c3d = test::data(kShared + "walking2.c3d");
    ASSERT_EQ(test::runCommand(exe() + " convert " + c3d + " --quiet --out-dir " + lab.string()).exitCode, 0);
    ASSERT_EQ(test::runCommand(exe() + " convert " + c3d + " --quiet --axes x,z,-y --out-dir " + model.string()).exitCode, 0);
    const MarkerTrajectories a = readTrc((lab / "walking2.trc").string()), b = readTrc((model / "walking2.trc").string());
    const Table ga = readTable((lab / "walking2_grf.mot").string()), gb = readTable((model / "walking2_grf.mot").string());
    for (int f : {0, 300, 700, 1200})
        for (Eigen::Index k = 0; k < a.xyz.cols(); k += 3) {
            if (std::isnan(a.xyz(f, k))) continue;
            EXPECT_DOUBLE_EQ(b.xyz(f, k), a.xyz(f, k));
            EXPECT_DOUBLE_EQ(b.xyz(f, k + 1), a.xyz(f, k + 2));
            EXPECT_DOUBLE_EQ(b.xyz(f, k + 2), -a.xyz(f, k + 1));
        }
    for (int s : {0, 6300, 9000})
        for (Eigen::Index k = 0; k < ga.data.cols(); k += 3) {
            EXPECT_NEAR(gb.data(s, k), ga.data(s, k), 1e-12);
            EXPECT_NEAR(gb.data(s, k + 1), ga.data(s, k + 2), 1e-12);
            EXPECT_NEAR(gb.data(s, k + 2), -ga.data(s, k + 1), 1e-12);
        }
}

// The foot each ground load acts on, found from the markers and the centre
// of pressure alone, equals what OpenSim's own pipelines assign by hand:
// gait2392 walking (subject01_walk1_grf.xml) and Rajagopal running
// (externalLoads_run.xml), each with a clear margin to the other foot.
TEST(FootAssignment, MatchesTheExternalLoadsOpenSimsPipelinesShip) {
    struct Reference {
        const char* model;
        const char* trc;
        const char* loads;
    };
    const Reference refs[] = {{test::kCaseJ.model, "opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1.trc",
                               "opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1_grf.xml"},
                              {test::kCaseL.model, "opensim-models_c71a184/Pipelines/Rajagopal/subject01_run.trc",
                               "opensim-models_c71a184/Pipelines/Rajagopal/externalLoads_run.xml"}};
    for (const Reference& r : refs) {
        const Model model = loadOsimModel(test::data(r.model));
        const ExternalLoadsSpec spec = readExternalLoads(test::data(r.loads));
        const std::vector<GroundLoadTrack> tracks = findGroundLoadTracks(spec, readTable(spec.dataFile));
        ASSERT_EQ(tracks.size(), spec.forces.size());
        const std::vector<FootAssignment> feet = assignLoadsToFeet(model, readTrc(test::data(r.trc)), tracks);
        for (std::size_t k = 0; k < feet.size(); ++k) {
            std::printf("%s %s: %s (OpenSim's setup: %s), %d contact frames, %.0f mm vs %.0f mm\n", r.loads, tracks[k].name.c_str(),
                        feet[k].body.c_str(), spec.forces[k].appliedToBody.c_str(), feet[k].contactFrames, 1e3 * feet[k].meanDistance,
                        1e3 * feet[k].runnerUpDistance);
            EXPECT_EQ(feet[k].body, spec.forces[k].appliedToBody) << r.loads << " " << tracks[k].name;
            EXPECT_GT(feet[k].contactFrames, 20);
            EXPECT_GT(feet[k].runnerUpDistance, 1.5 * feet[k].meanDistance);
        }
    }
}

TEST(FootAssignment, AModelWithoutFeetIsAClearError) {
    const Model arm = loadOsimModel(test::data("opensim-core/Applications/ID/tests/resources/arm26.osim"));
    const C3dTrial trial = readC3d(test::data(kShared + "walking2.c3d"));
    const Eigen::Matrix3d axes = parseLabAxes("x,z,-y", "test");
    const std::vector<GroundLoadTrack> plates =
        findGroundLoadTracks(makePlateExternalLoads({"?", "?"}, ""), makeGroundReactionTable(trial, axes, 0));
    ASSERT_EQ(plates.size(), 2u);
    try {
        assignLoadsToFeet(arm, makeMarkerTrajectories(trial, axes), plates);
        FAIL() << "assigned plates to the feet of an arm";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("name the bodies instead"), std::string::npos) << e.what();
    }
    const fs::path dir = freshDir("nofeet");
    const test::CommandOutput wrongCount = test::runCommand(exe() + " convert " + test::data(kShared + "walking2.c3d") + " --out-dir " +
                                                            dir.string() + " --bodies calcn_r");
    EXPECT_NE(wrongCount.exitCode, 0);
    EXPECT_NE(wrongCount.text.find("has 2 plates"), std::string::npos) << wrongCount.text;
    const test::CommandOutput badAxes = test::runCommand(exe() + " convert " + test::data(kShared + "walking2.c3d") + " --axes x,y,-z");
    EXPECT_NE(badAxes.exitCode, 0);
    EXPECT_NE(badAxes.text.find("--axes"), std::string::npos) << badAxes.text;
}

// rtmsk ik --c3d and rtmsk id --c3d (plates assigned to the feet) give what
// the same tools give on the files rtmsk convert wrote: the C3D path adds
// nothing of its own.
TEST(Convert, IkAndIdTakeTheC3dDirectly) {
    const fs::path dir = freshDir("ik_id");
    const std::string c3d = test::data(kShared + "walking2.c3d"), model = test::data(kRajagopal);
    const std::string common = " --quiet --model " + model + " --time-range 3.0,3.4";
    ASSERT_EQ(test::runCommand(exe() + " convert " + c3d + " --quiet --axes x,z,-y --model " + model + " --out-dir " + dir.string()).exitCode, 0);
    const test::CommandOutput ikC3d = test::runCommand(exe() + " ik" + common + " --c3d " + c3d + " --axes x,z,-y --out " + (dir / "c3d_ik.mot").string());
    ASSERT_EQ(ikC3d.exitCode, 0) << ikC3d.text;
    const test::CommandOutput ikTrc =
        test::runCommand(exe() + " ik" + common + " --trc " + (dir / "walking2.trc").string() + " --out " + (dir / "trc_ik.mot").string());
    ASSERT_EQ(ikTrc.exitCode, 0) << ikTrc.text;
    const Table a = readTable((dir / "c3d_ik.mot").string()), b = readTable((dir / "trc_ik.mot").string());
    ASSERT_EQ(a.time.size(), b.time.size());
    ASSERT_GT(a.time.size(), 90);
    const double ikWorst = (a.data - b.data).cwiseAbs().maxCoeff();
    const test::CommandOutput idC3d = test::runCommand(exe() + " id --quiet --cutoff 6 --model " + model + " --coordinates " + (dir / "c3d_ik.mot").string() +
                                                       " --c3d " + c3d + " --axes x,z,-y --out " + (dir / "c3d_id.sto").string());
    ASSERT_EQ(idC3d.exitCode, 0) << idC3d.text;
    EXPECT_NE(idC3d.text.find("2 plate(s)"), std::string::npos) << idC3d.text;
    const test::CommandOutput idXml = test::runCommand(exe() + " id --quiet --cutoff 6 --model " + model + " --coordinates " + (dir / "c3d_ik.mot").string() +
                                                       " --external-loads " + (dir / "walking2_external_loads.xml").string() + " --out " +
                                                       (dir / "xml_id.sto").string());
    ASSERT_EQ(idXml.exitCode, 0) << idXml.text;
    const Table c = readTable((dir / "c3d_id.sto").string()), d = readTable((dir / "xml_id.sto").string());
    const double idWorst = (c.data - d.data).cwiseAbs().maxCoeff(), idLargest = d.data.cwiseAbs().maxCoeff();
    std::printf("ik --c3d vs --trc of the conversion: worst %.2e deg; id --c3d vs --external-loads: worst %.2e (largest %.0f)\n", ikWorst,
                idWorst, idLargest);
    EXPECT_LT(ikWorst, 1e-4);  // the TRC holds 9 digits: the solver starts from a hair's breadth away
    // The .mot's 8 decimals: a point rounded by 5e-9 m under ~1 kN moves a moment by 5e-6 N m.
    EXPECT_LT(idWorst, 1e-5);
}

}  // namespace
}  // namespace rtmsk

namespace rtmsk {
namespace {

// rtmsk analyze delay on case J (gait2392 walking, 60 Hz, two plates): the
// delay it measures by cross-correlating joint moments must be the causal
// filter's own analytic group delay, sqrt(2) / (2 pi fc), within 15 % (the
// moments' content is not all at 0 Hz, and the frames are 17 ms apart);
// aligning by it can only reduce the error; the bounds are ordered.
TEST(DelayAnalysis, MeasuredDelayIsTheFiltersGroupDelayAndTheBoundsAreOrdered) {
    const fs::path dir = freshDir("delay");
    const std::string gait = test::data("opensim-models/Pipelines/Gait2392_Simbody/");
    const test::CommandOutput o = test::runCommand(exe() + " analyze delay --quiet --setup " + gait + "/subject01_Setup_IK.xml --model " +
                                                   test::data(test::kCaseJ.model) + " --external-loads " + gait + "/subject01_walk1_grf.xml --out-dir " +
                                                   dir.string());
    ASSERT_EQ(o.exitCode, 0) << o.text;
    std::printf("%s", o.text.c_str());
    std::ifstream csv(dir / "delay_analysis.csv");
    std::string line;
    std::getline(csv, line);
    EXPECT_EQ(line, "cutoff_hz,delay_ms,analytic_group_delay_ms,rmse_nm,time_aligned_rmse_nm");
    int rows = 0;
    double lastDelay = 1e9, worstRelative = 0;
    while (std::getline(csv, line)) {
        double fc, delay, analytic, rmse, aligned;
        ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf", &fc, &delay, &analytic, &rmse, &aligned), 5) << line;
        ++rows;
        if (fc <= 10) worstRelative = std::max(worstRelative, std::abs(delay - analytic) / analytic);
        EXPECT_LE(aligned, rmse + 1e-9) << fc << " Hz";
        EXPECT_LT(delay, lastDelay) << "the delay falls as the cut-off rises (" << fc << " Hz)";
        lastDelay = delay;
    }
    std::printf("measured vs analytic group delay, 1-10 Hz: worst %.1f %%\n", 100 * worstRelative);
    EXPECT_EQ(rows, 15) << "1 to 15 Hz: a quarter of 60 Hz";
    EXPECT_LT(worstRelative, 0.15);
    // The figure marks both bounds and names its axes, its labels apart (issue 36).
    test::expectLegibleSvg((dir / "delay_analysis.svg").string(), {"lower bound", "upper bound", "real-time low-pass cut-off (Hz)",
                                                                    "joint-moment RMSE (N m)", "delay (ms)"});
    EXPECT_NE(test::readText((dir / "delay_analysis.txt").string()).find("lower bound"), std::string::npos);
    std::smatch lower, upper;
    ASSERT_TRUE(std::regex_search(o.text, lower, std::regex("lower bound +([0-9]+) Hz")));
    ASSERT_TRUE(std::regex_search(o.text, upper, std::regex("upper bound +([0-9]+) Hz")));
    EXPECT_LE(std::stoi(lower[1]), std::stoi(upper[1]));
    // Per DOF: every compared coordinate at every cut-off; their mean is the
    // overall figure (each coordinate has the same cycles).
    std::ifstream perDof(dir / "delay_analysis_per_dof.csv");
    std::getline(perDof, line);
    EXPECT_EQ(line, "cutoff_hz,coordinate,rmse_nm,time_aligned_rmse_nm");
    std::map<double, std::vector<double>> byCutoff;
    while (std::getline(perDof, line)) {
        double fc, rmse, aligned;
        char name[128];
        ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%127[^,],%lf,%lf", &fc, name, &rmse, &aligned), 4) << line;
        byCutoff[fc].push_back(rmse);
    }
    EXPECT_EQ(byCutoff.size(), 15u);
    std::ifstream again(dir / "delay_analysis.csv");
    std::getline(again, line);
    while (std::getline(again, line)) {
        double fc, delay, analytic, rmse, aligned;
        std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf", &fc, &delay, &analytic, &rmse, &aligned);
        const auto& v = byCutoff[fc];
        ASSERT_EQ(v.size(), 17u) << fc;
        double mean = 0;
        for (double x : v) mean += x / static_cast<double>(v.size());
        EXPECT_NEAR(mean, rmse, 1e-3 * rmse + 1e-6) << fc << " Hz";
    }
    EXPECT_NE(test::readText((dir / "delay_analysis.txt").string()).find("knee_angle_r"), std::string::npos);
}

}  // namespace
}  // namespace rtmsk
