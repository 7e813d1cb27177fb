// OpenSense's workflow against OpenSim's own outputs: the IMU placer on
// case E (opensim-core's testOpenSense standard, which OpenSim's CI requires
// to be equal) and on the OpenSense tutorial's Rajagopal model (OpenSim 4.6).
#include <gtest/gtest.h>

#include <filesystem>

#include "algorithm/ik/ik.hpp"
#include "cases.hpp"
#include "io/table_io.hpp"
#include "multibody/kinematics.hpp"
#include "tools/ik_tool.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "plugins/host/sample_check.hpp"
#include "test_support.hpp"
#include "tools/imu_tool.hpp"

namespace rtmsk {
namespace {

using test::data;
const std::string kOpenSense = "opensim-core/Applications/opensense/tests/resources/";

// Largest angle (rad) between the frames, largest distance (m) between the origins.
struct FrameAgreement {
    double angle = 0, distance = 0;
    int compared = 0;
};
FrameAgreement compareImus(const Model& reference, const std::vector<Imu>& ours) {
    FrameAgreement a;
    for (const Imu& imu : ours) {
        const Imu* theirs = nullptr;
        for (const auto& r : reference.imus)
            if (r.name == imu.name) theirs = &r;
        EXPECT_NE(theirs, nullptr) << imu.name;
        if (!theirs) continue;
        EXPECT_EQ(theirs->body, imu.body) << imu.name;
        a.angle = std::max(a.angle, Eigen::AngleAxisd(theirs->X_BS.R.transpose() * imu.X_BS.R).angle());
        a.distance = std::max(a.distance, (theirs->X_BS.p - imu.X_BS.p).norm());
        ++a.compared;
    }
    return a;
}

TEST(ImuPlacer, CaseEEqualsOpenSimsCalibratedModel) {
    const ImuPlacerSetup setup = readImuPlacerSetup(data(kOpenSense + "imuPlacer.xml"));
    const Model model = loadOsimModel(setup.modelFile);
    EXPECT_TRUE(model.imus.empty());
    const ImuPlacerResult r = runImuPlacer(model, setup);
    ASSERT_EQ(r.imus.size(), 8u);
    const Model reference = loadOsimModel(data(kOpenSense + "std_calibrated_subject07.osim"));
    ASSERT_EQ(reference.imus.size(), 8u);
    const FrameAgreement a = compareImus(reference, r.imus);
    EXPECT_EQ(a.compared, 8);
    EXPECT_LT(a.angle, 1e-6);
    EXPECT_LT(a.distance, 1e-12);
    std::printf("case E: 8 IMU frames, worst %.2e rad and %.1e m from std_calibrated_subject07.osim; heading %.6f deg\n", a.angle, a.distance,
                r.headingCorrection * 180 / M_PI);

    // The written model loads back (ours and OpenSim's reader) with the same frames.
    const auto out = std::filesystem::temp_directory_path() / ("rtmsk_imu_" + std::to_string(getpid())) / "calibrated.osim";
    writeCalibratedModel(setup.modelFile, r.imus, model, out.string());
    const Model written = loadOsimModel(out.string());
    const FrameAgreement back = compareImus(written, r.imus);
    EXPECT_EQ(back.compared, 8);
    EXPECT_LT(back.angle, 1e-14);
    std::filesystem::remove_all(out.parent_path());
}

TEST(ImuPlacer, OpenSenseTutorialEqualsOpenSim46) {
    ImuPlacerSetup setup = readImuPlacerSetup(data("opensim46/imu/imuPlacer_Setup.xml"));
    // OpenSim ran it beside the tutorial's model and calibration row (opensim46/README.md).
    setup.modelFile = data("opensim-models/Models/Rajagopal_OpenSense/Rajagopal2015_opensense.osim");
    setup.orientationsFile = data("opensim-models/Tutorials/Inverese_Kinematics_with_IMUs/placement_orientations.sto");
    const Model model = loadOsimModel(setup.modelFile);
    const ImuPlacerResult r = runImuPlacer(model, setup);
    const Model reference = loadOsimModel(data("opensim46/imu/Rajagopal2015_opensense_calibrated.osim"));
    ASSERT_EQ(r.imus.size(), reference.imus.size());
    const FrameAgreement a = compareImus(reference, r.imus);
    EXPECT_EQ(a.compared, static_cast<int>(reference.imus.size()));
    EXPECT_LT(a.angle, 1e-6);
    EXPECT_LT(a.distance, 1e-12);
    std::printf("OpenSense tutorial: %d IMU frames, worst %.2e rad and %.1e m from OpenSim 4.6's; heading %.6f deg\n", a.compared, a.angle,
                a.distance, r.headingCorrection * 180 / M_PI);
}

// OpenSense's IMU IK of the tutorial's walk (OpenSim 4.6, its setup): every
// frame's objective no worse than OpenSim's (ours converges further), the
// coordinates within 0.5 deg RMS (the aim; all are observable from
// the 8 sensors but the pelvis translations, which stay at their defaults).
TEST(ImuIk, TutorialWalkAgreesWithOpenSim46) {
    ImuIkSetup setup = readImuIkSetup(data("opensim46/imu/imuInverseKinematics_Setup.xml"));
    setup.modelFile = data("opensim46/imu/Rajagopal2015_opensense_calibrated.osim");
    setup.orientationsFile = data("opensim-models/Tutorials/Inverese_Kinematics_with_IMUs/walking_orientations.sto");
    const Model model = loadOsimModel(setup.modelFile);
    const ImuIkResult r = runImuIk(model, setup);
    const Table q = readTable(data("opensim46/imu/walking_motion.sto"));
    const Table e = readTable(data("opensim46/imu/walking_motion_orientationErrors.sto"));
    ASSERT_EQ(r.time.size(), q.time.size());
    EXPECT_LT((r.time - q.time).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_EQ(r.sensors, e.labels);  // OpenSim's column order (the frames' body order)
    EXPECT_EQ(r.unconverged, 0);
    const Table ours = makeCoordinatesTable(model, r.time, r.q);
    std::vector<std::string> rotations;
    for (const auto& c : model.coordinates)
        if (c.motionType == MotionType::Rotational && q.findColumn(c.name) >= 0) rotations.push_back(c.name);
    Eigen::MatrixXd oursRot(r.time.size(), static_cast<Eigen::Index>(rotations.size()));
    for (std::size_t k = 0; k < rotations.size(); ++k) oursRot.col(static_cast<Eigen::Index>(k)) = ours.data.col(ours.requireColumn(rotations[k], "ours"));
    const auto w = test::compareColumns(q, rotations, oursRot);
    std::printf("IMU IK vs OpenSim 4.6, worst 5 coordinates by RMS (deg):");
    for (int i = 0; i < 5; ++i) std::printf(" %s %.3f (max %.3f)", w[i].name.c_str(), w[i].rms, w[i].max);
    for (const auto& c : w) EXPECT_LE(c.rms, 0.5) << c.name;
    double worst = 0, mean = 0;
    for (Eigen::Index f = 0; f < r.time.size(); ++f) {
        const double theirs = 0.5 * e.data.row(f).squaredNorm() / static_cast<double>(e.labels.size());
        const double ratio = r.objective[f] / theirs;
        worst = std::max(worst, ratio);
        mean += ratio / static_cast<double>(r.time.size());
        EXPECT_LE(ratio, 1 + 1e-6) << "t = " << r.time[f];
    }
    std::printf("\nobjective ours / OpenSim's: worst %.7f, mean %.5f over %d frames; %.1f us per frame\n", worst, mean,
                static_cast<int>(r.time.size()), 1e6 * r.solveSeconds / static_cast<double>(r.time.size()));
}

// Case A' (opensim-core's testIK): body orientations from forward kinematics
// of the reference motion, one sensor per body at its origin, weight 1; IMU
// IK must give the motion back (OpenSim asserts 0.1 deg RMS, pelvis
// translations skipped).
TEST(ImuIk, RecoversTheMotionOfCaseAPrime) {
    Model model = loadOsimModel(data(test::kCaseA.model));
    for (std::size_t b = 1; b < model.bodies.size(); ++b) model.imus.push_back({model.bodies[b].name + "_imu", static_cast<int>(b), Transform{}});
    const Table motion = readTable(data("opensim-core/Applications/IK/tests/resources/std_subject01_walk1_ik.mot"));
    std::vector<OrientationTask> tasks;
    for (std::size_t i = 0; i < model.imus.size(); ++i) tasks.push_back({static_cast<int>(i), 1.0});
    IkSettings settings;
    settings.accuracy = 1e-4;
    const IkProblem problem(model, {}, {}, settings, tasks);
    IkWorkspace ws(problem);
    KinematicsData k(model);
    const int n = model.getNumCoordinates();
    Eigen::MatrixXd recovered(motion.time.size(), n), expected(motion.time.size(), n);
    std::vector<Eigen::Matrix3d> measured(tasks.size());
    for (Eigen::Index f = 0; f < motion.time.size(); ++f) {
        Eigen::VectorXd q = model.getDefaultQ();
        for (int c = 0; c < n; ++c) {
            const int col = motion.findColumn(model.coordinates[c].name);
            if (col < 0) continue;
            q[c] = motion.data(f, col) * (model.coordinates[c].motionType == MotionType::Rotational ? M_PI / 180 : 1.0);
        }
        calcPositionKinematics(model, k, q, false);
        for (std::size_t i = 0; i < tasks.size(); ++i) measured[i] = k.X_GB[static_cast<std::size_t>(model.imus[i].body)].R;
        recovered.row(f) = solveIkFrame(problem, ws, Eigen::Matrix3Xd(3, 0), Eigen::VectorXd(0), measured).q.transpose();
        expected.row(f) = q.transpose();
    }
    double worst = 0;
    std::string worstName;
    for (int c = 0; c < n; ++c) {
        if (model.coordinates[c].motionType != MotionType::Rotational) continue;
        const double rms = std::sqrt((recovered.col(c) - expected.col(c)).squaredNorm() / static_cast<double>(motion.time.size())) * 180 / M_PI;
        if (rms > worst) worst = rms, worstName = model.coordinates[c].name;
    }
    EXPECT_LT(worst, 0.1);
    std::printf("case A': %d frames, %zu body sensors, worst rotational coordinate %s %.2e deg RMS from the reference\n",
                static_cast<int>(motion.time.size()), tasks.size(), worstName.c_str(), worst);
}

// Mixed IK: the markers and body orientations of the same poses in one
// problem (each term normalised by its own weights, as Simbody's Markers and
// OrientationSensors goals are) give the poses back; with the orientations
// rotated 5 degrees away the solution moves, and neither term alone is at
// its own optimum.
TEST(ImuIk, MarkersAndOrientationsTogether) {
    Model model = loadOsimModel(data(test::kCaseA.model));
    for (std::size_t b = 1; b < model.bodies.size(); ++b) model.imus.push_back({model.bodies[b].name + "_imu", static_cast<int>(b), Transform{}});
    const Table motion = readTable(data("opensim-core/Applications/IK/tests/resources/std_subject01_walk1_ik.mot"));
    std::vector<OrientationTask> orientations;
    for (std::size_t i = 0; i < model.imus.size(); ++i) orientations.push_back({static_cast<int>(i), 1.0});
    std::vector<MarkerTask> markers;
    for (std::size_t m = 0; m < model.markers.size(); ++m) markers.push_back({static_cast<int>(m), 1.0});
    const IkProblem problem(model, markers, {}, IkSettings{}, orientations);
    IkWorkspace ws(problem);
    KinematicsData k(model);
    const int n = model.getNumCoordinates();
    Eigen::Matrix3Xd obs(3, static_cast<Eigen::Index>(markers.size()));
    std::vector<Eigen::Matrix3d> measured(orientations.size());
    double worst = 0, moved = 0;
    for (Eigen::Index f = 0; f < motion.time.size(); f += 6) {
        Eigen::VectorXd q = model.getDefaultQ();
        for (int c = 0; c < n; ++c)
            if (const int col = motion.findColumn(model.coordinates[c].name); col >= 0)
                q[c] = motion.data(f, col) * (model.coordinates[c].motionType == MotionType::Rotational ? M_PI / 180 : 1.0);
        calcPositionKinematics(model, k, q, false);
        for (std::size_t m = 0; m < markers.size(); ++m) obs.col(static_cast<Eigen::Index>(m)) = calcMarkerLocation(model, k, static_cast<int>(m));
        for (std::size_t i = 0; i < orientations.size(); ++i) measured[i] = k.X_GB[static_cast<std::size_t>(model.imus[i].body)].R;
        worst = std::max(worst, (solveIkFrame(problem, ws, obs, Eigen::VectorXd(0), measured).q - q).cwiseAbs().maxCoeff());
        const Eigen::Matrix3d tilt = Eigen::AngleAxisd(5 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
        for (auto& R : measured) R = tilt * R;
        const IkFrameResult& r = solveIkFrame(problem, ws, obs, Eigen::VectorXd(0), measured);
        moved = std::max(moved, (r.q - q).cwiseAbs().maxCoeff());
        EXPECT_GT(r.rmsError, 1e-4);                       // the markers no longer fit exactly
        EXPECT_LT(r.orientationError.maxCoeff(), 5 * M_PI / 180);  // nor do the tilted sensors
        solveIkFrame(problem, ws, obs, Eigen::VectorXd(0), measured);
    }
    EXPECT_LT(worst, 1e-7);
    EXPECT_GT(moved, 1e-3);
    std::printf("mixed IK: consistent markers and orientations recovered to %.1e; a 5 deg sensor tilt moves the pose by up to %.3f rad\n",
                worst, moved);
}

// The commands: rtmsk imu place writes a model rtmsk reads back with its IMUs;
// rtmsk ik --setup on an IMUInverseKinematicsTool setup writes both tables.
TEST(ImuCommands, PlaceThenTrack) {
    const auto dir = std::filesystem::temp_directory_path() / ("rtmsk_imucli_" + std::to_string(getpid()));
    std::filesystem::remove_all(dir);
    const std::string tutorial = data("opensim-models/Tutorials/Inverese_Kinematics_with_IMUs/");
    const std::string calibrated = (dir / "calibrated.osim").string();
    auto r = test::runCommand(std::string(RTMSK_EXE) + " imu place --setup " + data("opensim46/imu/imuPlacer_Setup.xml") + " --model " +
                              data("opensim-models/Models/Rajagopal_OpenSense/Rajagopal2015_opensense.osim") + " --orientations " + tutorial +
                              "placement_orientations.sto --output " + calibrated + " --quiet");
    ASSERT_EQ(r.exitCode, 0) << r.text;
    EXPECT_NE(r.text.find("placed 8 IMUs"), std::string::npos) << r.text;
    EXPECT_EQ(loadOsimModel(calibrated).imus.size(), 8u);
    r = test::runCommand(std::string(RTMSK_EXE) + " ik --setup " + data("opensim46/imu/imuInverseKinematics_Setup.xml") + " --model " + calibrated +
                         " --orientations " + tutorial + "walking_orientations.sto --results-dir " + dir.string());
    ASSERT_EQ(r.exitCode, 0) << r.text;
    EXPECT_NE(r.text.find("8 sensors, 650 frames"), std::string::npos) << r.text;
    EXPECT_EQ(readTable((dir / "walking_motion.sto").string()).time.size(), 650);
    EXPECT_EQ(readTable((dir / "walking_motion_orientationErrors.sto").string()).labels.size(), 8u);
    r = test::runCommand(std::string(RTMSK_EXE) + " imu place --setup " + data("opensim46/imu/imuPlacer_Setup.xml") + " --model " +
                         data("opensim-models/Models/Rajagopal_OpenSense/Rajagopal2015_opensense.osim") + " --orientations " + tutorial +
                         "walking_orientations.sto --output " + calibrated + " --quiet");
    EXPECT_EQ(r.exitCode, 0) << r.text;  // the placer uses the first row of a longer file, as OpenSim's
    // Issue 36: a setup without an output (and no --output) writes OpenSense's default name in the current
    // folder, instead of doing the work and then "nothing written". (The shared setup names one: a copy without it.)
    std::string setup = test::readText(data("opensim46/imu/imuPlacer_Setup.xml"));
    const auto a = setup.find("<output_model_file>"), b = setup.find("</output_model_file>");
    ASSERT_NE(a, std::string::npos);
    setup.erase(a, b + 20 - a);
    std::ofstream(dir / "placer_without_output.xml") << setup;
    r = test::runCommand("cd " + dir.string() + " && " + RTMSK_EXE + " imu place --setup " + (dir / "placer_without_output.xml").string() + " --model " +
                         data("opensim-models/Models/Rajagopal_OpenSense/Rajagopal2015_opensense.osim") + " --orientations " + tutorial +
                         "placement_orientations.sto --quiet");
    EXPECT_EQ(r.exitCode, 0) << r.text;
    EXPECT_NE(r.text.find("calibrated_Rajagopal2015_opensense.osim"), std::string::npos) << "the name it chose is said: " << r.text;
    EXPECT_EQ(loadOsimModel((dir / "calibrated_Rajagopal2015_opensense.osim").string()).imus.size(), 8u) << r.text;
    // A file nobody may write is never replaced, even by root (a reference dataset's, which a setup's relative output can name).
    std::filesystem::permissions(calibrated, std::filesystem::perms::owner_read | std::filesystem::perms::group_read | std::filesystem::perms::others_read);
    const std::string before = test::readText(calibrated);
    r = test::runCommand(std::string(RTMSK_EXE) + " imu place --setup " + data("opensim46/imu/imuPlacer_Setup.xml") + " --model " +
                         data("opensim-models/Models/Rajagopal_OpenSense/Rajagopal2015_opensense.osim") + " --orientations " + tutorial +
                         "placement_orientations.sto --output " + calibrated + " --quiet");
    EXPECT_EQ(r.exitCode, 1) << r.text;
    EXPECT_NE(r.text.find(calibrated + " exists and is read-only"), std::string::npos) << r.text;
    EXPECT_EQ(test::readText(calibrated), before);
    std::filesystem::remove_all(dir);
}

// The static phase's average: q and -q are the same rotation; rotations
// symmetric about one give it back; the spread is the largest angle away.
TEST(QuaternionMean, EigenvectorMeanOfAStaticPhase) {
    const Eigen::Quaterniond centre(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
    std::vector<Eigen::Quaterniond> samples;
    for (double a : {-0.02, -0.01, 0.01, 0.02}) {
        Eigen::Quaterniond q = centre * Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()));
        if (a > 0) q.coeffs() = -q.coeffs();  // the same rotations, the other sign
        samples.push_back(q);
    }
    double spread = 0;
    const Eigen::Quaterniond mean = calcQuaternionMean(samples, &spread);
    EXPECT_LT(mean.angularDistance(centre), 1e-12);
    EXPECT_NEAR(spread, 0.02, 1e-12);
    EXPECT_LT(calcQuaternionMean({centre}).angularDistance(centre), 1e-15);
}

// The ABI boundary: a driver's orientations are normalised when nearly unit,
// a non-rotation becomes "no orientation" (counted), a missing array refuses
// the sample.
TEST(DriverOrientations, CheckedAtTheBoundary) {
    plugins::SampleCheck check(0, 0, 3);
    const double good[12] = {1.001, 0, 0, 0, 0.5, 0.5, 0.5, 0.5, NAN, NAN, NAN, NAN};
    rtmsk_driver_sample s{};
    s.struct_size = sizeof s;
    s.device_time_s = 0;
    s.orientations = good;
    ASSERT_TRUE(check.accept(s));
    EXPECT_NEAR(check.getOrientations()[0], 1.0, 1e-15);
    EXPECT_EQ(check.getOrientations()[4], 0.5);
    EXPECT_TRUE(std::isnan(check.getOrientations()[8]));
    EXPECT_EQ(check.getFaults().badValues, 0u);
    const double bad[12] = {2, 0, 0, 0, INFINITY, 0, 0, 0, 0, 0, 0, 0};
    s.orientations = bad;
    s.device_time_s = 0.01;
    ASSERT_TRUE(check.accept(s));
    for (int k = 0; k < 12; ++k) EXPECT_TRUE(std::isnan(check.getOrientations()[k])) << k;
    EXPECT_EQ(check.getFaults().badValues, 1u);
    s.orientations = nullptr;
    EXPECT_FALSE(check.accept(s));
    EXPECT_EQ(check.getFaults().badSamples, 1u);
}

// A sample's time must be a number that can be placed: NaN, +inf and -inf
// (a driver's -inf; a Motive impostor's Inf time stamp) are refused whole and
// counted, never written as a time column.
TEST(DriverOrientations, NonFiniteTimesAreRefusedAndCounted) {
    plugins::SampleCheck check(0, 0, 1);
    const double orientation[4] = {1, 0, 0, 0};
    rtmsk_driver_sample s{};
    s.struct_size = sizeof s;
    s.orientations = orientation;
    for (double t : {NAN, INFINITY, -INFINITY}) {
        s.device_time_s = t;
        EXPECT_FALSE(check.accept(s)) << t;
    }
    EXPECT_EQ(check.getFaults().badSamples, 3u);
    s.device_time_s = 1e300;  // finite: accepted (times that do not increase are the filter's business, counted there)
    EXPECT_TRUE(check.accept(s));
}

// ABI 1.4's plate samples: passed when plausible; more than the ABI's
// bound, or a count without its array, refused whole (plates[] alone); a
// plate's sample that is not finite or absurd is NaN, counted as replaced.
TEST(DriverPlates, PlateSamplesCheckedAtTheBoundary) {
    plugins::SampleCheck check(0, 2);
    double plates[18] = {};
    std::vector<double> samples(9 * 2 * (RTMSK_MAX_PLATE_SAMPLES + 1), 1.0);
    rtmsk_driver_sample s{};
    s.struct_size = sizeof s;
    s.plates = plates;
    ASSERT_TRUE(check.accept(s));  // an older driver: none
    EXPECT_EQ(check.getPlateSampleCount(), 0u);
    EXPECT_TRUE(check.isPlateValid(0) && check.isPlateValid(1));
    plates[9 + 2] = INFINITY;  // plate 2's load refused: no load, and said so (a contact detector must not read it as a lift-off)
    s.device_time_s = 0.5;
    ASSERT_TRUE(check.accept(s));
    EXPECT_TRUE(check.isPlateValid(0));
    EXPECT_FALSE(check.isPlateValid(1));
    EXPECT_EQ(check.getPlates()[9 + 2], 0.0);
    plates[9 + 2] = 0;
    s.plate_sample_count = 3;
    s.plate_sample_interval_s = 0.001;
    s.plate_samples = samples.data();
    samples[9 * (2 * 1 + 1) + 2] = NAN;      // sample 1, plate 2: missing
    samples[9 * (2 * 2 + 0) + 4] = 1e300;    // sample 2, plate 1: absurd
    s.device_time_s = 1;
    ASSERT_TRUE(check.accept(s));
    EXPECT_EQ(check.getPlateSampleCount(), 3u);
    EXPECT_EQ(check.getPlateSamples()[0], 1.0);
    EXPECT_TRUE(std::isnan(check.getPlateSamples()[9 * 3]) && std::isnan(check.getPlateSamples()[9 * 3 + 8]));
    EXPECT_TRUE(std::isnan(check.getPlateSamples()[9 * 4]));
    EXPECT_EQ(check.getPlateSamples()[9 * 5], 1.0);
    EXPECT_EQ(check.getFaults().badValues, 2u);
    struct Broken {
        std::uint32_t count;
        double interval;
        const double* samples;
    };
    for (const Broken& b : {Broken{RTMSK_MAX_PLATE_SAMPLES + 1, 0.001, samples.data()}, Broken{2, 0.001, nullptr}, Broken{2, 0, samples.data()},
                            Broken{2, NAN, samples.data()}, Broken{2, -0.001, samples.data()}, Broken{2, 1.0, samples.data()}}) {
        s.plate_sample_count = b.count;
        s.plate_sample_interval_s = b.interval;
        s.plate_samples = b.samples;
        s.device_time_s += 1;
        ASSERT_TRUE(check.accept(s)) << b.count << " " << b.interval;
        EXPECT_EQ(check.getPlateSampleCount(), 0u) << b.count << " " << b.interval;
    }
    EXPECT_EQ(check.getFaults().badValues, 8u);
}

// ABI 1.3's inertial readings: passed when plausible, NaN per sensor when
// not delivered, missing, non-finite or absurd (counted as replaced).
TEST(DriverOrientations, InertialReadingsCheckedPerSensor) {
    plugins::SampleCheck check(0, 0, 3);
    const double orientations[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
    rtmsk_driver_sample s{};
    s.struct_size = sizeof s;
    s.orientations = orientations;
    ASSERT_TRUE(check.accept(s));  // a driver without them: NaN throughout, not a fault
    for (int k = 0; k < 9; ++k) EXPECT_TRUE(std::isnan(check.getAngularVelocities()[k]) && std::isnan(check.getAccelerations()[k])) << k;
    EXPECT_EQ(check.getFaults().badValues, 0u);
    const double omega[9] = {0.1, -2, 30, NAN, 0, 0, 1e4, 0, 0};          // rad/s: fine, missing, absurd
    const double accel[9] = {0, 0, 9.81, 0, 0, 9.81, 0, INFINITY, 9.81};  // m/s^2: fine, fine, not finite
    s.angular_velocities = omega;
    s.accelerations = accel;
    s.device_time_s = 0.01;
    ASSERT_TRUE(check.accept(s));
    EXPECT_EQ(check.getAngularVelocities()[2], 30);
    EXPECT_EQ(check.getAccelerations()[5], 9.81);
    for (int k = 3; k < 9; ++k) EXPECT_TRUE(std::isnan(check.getAngularVelocities()[k])) << k;
    for (int k = 6; k < 9; ++k) EXPECT_TRUE(std::isnan(check.getAccelerations()[k])) << k;
    EXPECT_EQ(check.getFaults().badValues, 1u);  // one sample with values replaced
}

// The quaternion reader: the cell layout, NaN sensors, and what is refused.
TEST(QuaternionTable, ReadsCellsAndRefusesBadOnes) {
    const auto dir = std::filesystem::temp_directory_path() / ("rtmsk_quat_" + std::to_string(getpid()));
    std::filesystem::create_directories(dir);
    auto write = [&](const std::string& name, const std::string& body) {
        const std::string path = (dir / name).string();
        std::FILE* f = std::fopen(path.c_str(), "w");
        std::fputs(("DataType=Quaternion\nversion=3\nendheader\ntime\ta_imu\tb_imu\n" + body).c_str(), f);
        std::fclose(f);
        return path;
    };
    const QuaternionTable q = readQuaternionTable(write("ok.sto", "0\t1,0,0,0\t0.5,0.5,0.5,0.5\n0.01\tnan,nan,nan,nan\t0,1,0,0\n"));
    ASSERT_EQ(q.table.labels.size(), 2u);
    EXPECT_EQ(q.at(0, 1).coeffs(), Eigen::Quaterniond(0.5, 0.5, 0.5, 0.5).coeffs());
    EXPECT_TRUE(std::isnan(q.at(1, 0).w()));
    auto errorOf = [&](const std::string& body) {
        try {
            readQuaternionTable(write("bad.sto", body));
        } catch (const std::exception& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_NE(errorOf("0\t1,0,0\t1,0,0,0\n").find("bad.sto:5"), std::string::npos);
    EXPECT_NE(errorOf("0\t2,0,0,0\t1,0,0,0\n").find("norm"), std::string::npos);
    EXPECT_NE(errorOf("0\t1,0,0,0\n").find("2 cells"), std::string::npos);
    EXPECT_NE(errorOf("0\t1,0,0,0\t1,0,0,0\n0\t1,0,0,0\t1,0,0,0\n").find("strictly increase"), std::string::npos);
    std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace rtmsk
