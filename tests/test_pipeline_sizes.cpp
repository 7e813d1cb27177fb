// Frames sized at start-up: a model beyond the old compile-time maxima (case
// M: 58 coordinates, 8 couplers) runs live and equals offline IK; ten force
// plates give the joint moments one plate gives (the same total load split
// ten ways); a driver that names more markers than it can deliver is refused.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "parsers/osim/osim_loader.hpp"
#include "pipeline_support.hpp"
#include "tools/ik_tool.hpp"

using namespace rtmsk;
using namespace rtmsk::test;

namespace {

const std::string kCaseM = "opensim-core/Applications/IK/tests/resources/";

std::string writeFile(const std::string& path, const std::string& text) {
    std::ofstream(path) << text;
    return path;
}

}  // namespace

TEST(PipelineSizes, CaseMFiftyEightCoordinatesRunLiveAndEqualOfflineIk) {
    const std::string dir = tempDir("caseM");
    // The setup's own task set, as a file the pipeline's ik.tasks can name.
    const std::string tasks = writeTasks(dir, data(kCaseM + "constraintTest_setup_ik.xml"));
    ASSERT_FALSE(readIkTaskSet(tasks).empty());
    const int frames = 60;
    std::ostringstream toml;
    toml << "instance = \"pm" << getpid() << "\"\n[model]\nfile = \"" << data(kCaseM + "constraintTest_ikOnly.osim") << "\"\n[ik]\nworkers = 1\ntasks = \""
         << tasks << "\"\naccuracy = 1e-3\nconstraint_weight = 10\n[driver]\nplugin = \"" PLUGIN_DIR "/rtmsk_driver_file_replay.so\"\n"
         << "[driver.options]\ntrc = \"" << data(kCaseM + "constraintTest.trc") << "\"\nspeed = 0\nmax_frames = " << frames
         << "\n[output]\ndirectory = \"" << dir << "/out\"\n";
    const RunResult run = runPipeline(writeFile(dir + "/pipeline.toml", toml.str()));
    ASSERT_EQ(run.exitCode, 0) << run.output;
    EXPECT_NE(run.output.find("frames sized for 58 coordinates"), std::string::npos) << run.output;

    const Model model = loadOsimModel(data(kCaseM + "constraintTest_ikOnly.osim"));
    ASSERT_EQ(model.getNumCoordinates(), 58);
    MarkerTrajectories trc = readTrc(data(kCaseM + "constraintTest.trc"));
    IkTrialOptions o;
    o.tasks = readIkTaskSet(tasks);
    o.settings.accuracy = 1e-3;
    o.settings.constraintWeight = 10;
    o.timeRange = std::pair{trc.time[0], trc.time[frames - 1]};
    const IkTrialResult offline = runIkTrial(model, trc, o);
    const Table live = readTable(dir + "/out/ik.mot");
    ASSERT_EQ(live.time.size(), offline.getNumFrames());
    ASSERT_EQ(static_cast<int>(live.labels.size()), 58);
    // One worker warm-starts from the same previous frame as the offline
    // tool, so the two solve the same problems: equal but for the text
    // round trip (17 significant digits).
    double worstDeg = 0;
    for (int f = 0; f < offline.getNumFrames(); ++f)
        for (int c = 0; c < 58; ++c) {
            const double scale = model.coordinates[static_cast<std::size_t>(c)].motionType == MotionType::Rotational ? 180 / M_PI : 1.0;
            worstDeg = std::max(worstDeg, std::abs(live.data(f, live.requireColumn(model.coordinates[static_cast<std::size_t>(c)].name, "ik.mot")) -
                                                   offline.q(f, c) * scale));
        }
    std::printf("case M live vs offline IK, %d frames, 58 coordinates: worst %.2e (deg or m)\n", offline.getNumFrames(), worstDeg);
    EXPECT_LT(worstDeg, 1e-9);
}

namespace {
// A synthetic run with `plates` plates sharing one load; returns tau.sto.
Table runWithPlates(int plates) {
    const std::string dir = tempDir("plates" + std::to_string(plates));
    std::ostringstream bodies;
    for (int p = 0; p < plates; ++p) bodies << (p ? ", " : "") << "\"foot_r\"";
    std::ostringstream toml;
    toml << "instance = \"pp" << getpid() << "n" << plates << "\"\n[model]\nfile = \"" RTMSK_MODELS_DIR "/rtmsk_demo.osim\"\n[ik]\nworkers = 1\n"
         << "[driver]\nplugin = \"" PLUGIN_DIR "/rtmsk_driver_synthetic.so\"\n[driver.options]\nmodel = \"" RTMSK_MODELS_DIR "/rtmsk_demo.osim\"\n"
         << "rate = 100\nduration = 1\nspeed = 0\nnoise_mm = 0\nplates = " << plates << "\n[loads]\nbodies = [" << bodies.str() << "]\n"
         << "[output]\ndirectory = \"" << dir << "/out\"\n";
    const RunResult run = runPipeline(writeFile(dir + "/pipeline.toml", toml.str()));
    EXPECT_EQ(run.exitCode, 0) << run.output;
    EXPECT_NE(run.output.find(std::to_string(plates) + " plates"), std::string::npos) << run.output;
    EXPECT_EQ(readAccount(run.output).acquired, 101u) << run.output;
    EXPECT_EQ(readAccount(run.output).dropped, 0u) << run.output;
    EXPECT_EQ(readAccount(run.output).recorded, 101u) << run.output;
    return readTable(dir + "/out/tau.sto");
}
}  // namespace

TEST(PipelineSizes, TenPlatesSharingALoadGiveTheMomentsOfOne) {
    const Table one = runWithPlates(1), ten = runWithPlates(10), none = runWithPlates(0);
    ASSERT_EQ(one.time.size(), 101);
    ASSERT_EQ(ten.time.size(), one.time.size());
    ASSERT_EQ(none.time.size(), one.time.size());
    double worst = 0, effect = 0;
    for (int r = 0; r < one.time.size(); ++r)
        for (int c = 0; c < one.data.cols(); ++c) {
            worst = std::max(worst, std::abs(ten.data(r, c) - one.data(r, c)) / std::max(1.0, std::abs(one.data(r, c))));
            effect = std::max(effect, std::abs(none.data(r, c) - one.data(r, c)));
        }
    std::printf("10 plates vs 1 plate: worst relative difference %.2e; the load itself moves tau by up to %.1f\n", worst, effect);
    EXPECT_LT(worst, 1e-9);  // the same sum in another order: rounding only
    EXPECT_GT(effect, 10.0);  // and the load matters (N m), so the comparison can fail
}

TEST(PipelineSizes, DriverNamingMoreMarkersThanItDeliversIsRefused) {
    const std::string dir = tempDir("toomany");
    const RunResult r = runPipeline(writeConfig(dir, "px" + std::to_string(getpid()), 1, "0", "", "subject01_walk1.trc", 1024,
                                                PLUGIN_TEST_DIR "/rtmsk_too_many_markers_driver.so"));
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.output.find("rtmsk_too_many_markers_driver.so: reports 1073741824 markers, more than it can deliver"), std::string::npos)
        << r.output;
}
