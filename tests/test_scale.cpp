// rtmsk scale against OpenSim's ScaleTool: case Q (T1, OpenSim's own
// testScale: gait2354 subject01) for the applied scale factors and the
// scaled, marker-placed model; then the gait2392 pipeline's own scale setup,
// whose scaled model must fit the walking trial as well as the model OpenSim
// made from the same setup.
#include <gtest/gtest.h>
#include <tinyxml2.h>

#include <cmath>
#include <filesystem>
#include <map>

#include "io/trc_io.hpp"
#include "multibody/model.hpp"
#include "multibody/geometry_path.hpp"
#include "multibody/kinematics.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "parsers/setup/ik_setup.hpp"
#include "parsers/setup/scale_setup.hpp"
#include "reference/simbody_system.hpp"
#include "test_support.hpp"
#include "tools/ik_tool.hpp"
#include "tools/scale_tool.hpp"

namespace rtmsk {
namespace {

namespace fs = std::filesystem;
using test::data;
using test::isTranslation;
const std::string kCaseQ = "opensim-core/Applications/Scale/tests/resources/";
const std::string kGait2392 = "opensim-models/Pipelines/Gait2392_Simbody/";

fs::path freshDir(const std::string& name) {
    const fs::path d = fs::temp_directory_path() / ("rtmsk_scale_" + std::to_string(getpid()) + "_" + name);
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

// Per force: the lengths that scale with its path, as the file holds them.
std::map<std::string, std::pair<double, double>> readMuscleLengths(const std::string& file) {
    tinyxml2::XMLDocument doc;
    EXPECT_EQ(doc.LoadFile(file.c_str()), tinyxml2::XML_SUCCESS) << file;
    std::map<std::string, std::pair<double, double>> out;
    const auto* model = doc.RootElement()->FirstChildElement("Model");
    const auto* objs = model->FirstChildElement("ForceSet")->FirstChildElement("objects");
    for (const auto* f = objs->FirstChildElement(); f; f = f->NextSiblingElement()) {
        const auto* ofl = f->FirstChildElement("optimal_fiber_length");
        const auto* tsl = f->FirstChildElement("tendon_slack_length");
        if (ofl && tsl) out[f->Attribute("name")] = {std::atof(ofl->GetText()), std::atof(tsl->GetText())};
    }
    return out;
}

struct CaseQ : ::testing::Test {
    static inline ScaleToolResult result;
    static inline fs::path out;
    static void SetUpTestSuite() {
        out = freshDir("q");
        const ScaleSetup setup = readScaleSetup(data(kCaseQ + "subject01_Setup_Scale.xml"));
        result = runScaleTool(setup, {out.string(), "", "", {}});
        writeScaleOutputs(result, setup, {out.string(), "", "", {}});
    }
};

// OpenSim's test: every factor within SimTK::SignificantReal (1.8e-14) of its standard.
TEST_F(CaseQ, AppliedScaleFactorsEqualOpenSims) {
    const auto standard = readScaleSet(data(kCaseQ + "std_subject01_scaleSet_applied.xml"));
    const auto written = readScaleSet((out / "subject01_scaleSet_applied.xml").string());
    ASSERT_EQ(standard.size(), written.size());
    double worst = 0;
    for (const auto& s : standard) {
        const auto it = std::find_if(written.begin(), written.end(), [&](const SegmentScale& w) { return w.segment == s.segment; });
        ASSERT_NE(it, written.end()) << "no scale for " << s.segment;
        worst = std::max(worst, (it->factors - s.factors).cwiseAbs().maxCoeff());
        EXPECT_LE((it->factors - s.factors).cwiseAbs().maxCoeff(), 1.8e-14) << s.segment << ": " << it->factors.transpose() << " vs "
                                                                           << s.factors.transpose();
    }
    std::printf("scale factors: worst difference %.3g over %zu segments\n", worst, standard.size());
}

// OpenSim's test: path-point locations of the output model within 1e-6 m of
// std_subject01_simbody.osim (which OpenSim printed with 6 significant digits),
// moving points evaluated in the default pose.
TEST_F(CaseQ, PathPointLocationsEqualOpenSims) {
    const Model ours = loadOsimModel((out / "subject01_simbody.osim").string());
    const Model standard = loadOsimModel(data(kCaseQ + "std_subject01_simbody.osim"));
    EXPECT_EQ(ours.name, "subject01");
    ASSERT_EQ(ours.paths.size(), standard.paths.size());
    const Eigen::VectorXd q0 = ours.getDefaultQ(), qs = standard.getDefaultQ();
    double worstPoint = 0;
    int points = 0;
    for (const auto& p : standard.paths) {
        const int i = ours.findPath(p.force);
        ASSERT_GE(i, 0) << p.force;
        ASSERT_EQ(ours.paths[i].points.size(), p.points.size()) << p.force;
        for (std::size_t k = 0; k < p.points.size(); ++k, ++points) {
            EXPECT_EQ(ours.bodies[ours.paths[i].points[k].body].name, standard.bodies[p.points[k].body].name);
            const double d =
                (calcPathPointLocationInBody(ours.paths[i].points[k], q0) - calcPathPointLocationInBody(p.points[k], qs)).cwiseAbs().maxCoeff();
            worstPoint = std::max(worstPoint, d);
            EXPECT_LE(d, 1e-6) << p.force << " point " << k;
        }
    }
    std::printf("path points: %d in %zu paths, worst %.3g m\n", points, standard.paths.size(), worstPoint);
}

// The placer's weighted objective (marker tasks and coordinate tasks) in a pose.
double calcPlacerObjective(const Model& model, const ScaleSetup& setup, const MarkerTrajectories& pose, const Eigen::VectorXd& q) {
    KinematicsData k(model);
    calcPositionKinematics(model, k, q, false);
    double markers = 0, coordinates = 0;
    for (const auto& t : setup.placerTasks) {
        if (!t.apply) continue;
        if (t.kind == IkTaskSpec::Kind::Marker) {
            const int m = model.findMarker(t.name), tm = pose.findMarker(t.name);
            if (m >= 0 && tm >= 0) markers += t.weight * (calcMarkerLocation(model, k, m) - pose.xyz.row(0).segment<3>(3 * tm).transpose()).squaredNorm();
        } else {
            const int c = model.findCoordinate(t.name);
            const double target = t.valueType == IkTaskSpec::ValueType::ManualValue ? t.manualValue : model.coordinates[c].defaultValue;
            coordinates += t.weight * (q[c] - target) * (q[c] - target);
        }
    }
    return markers + coordinates;
}

// The static pose as OpenSim's MarkerPlacer finds it: Simbody's Assembler
// with a Markers goal (the placer's weights) and a QValue goal per
// coordinate task, clamped coordinates restricted to their range, from the
// default pose, at the AssemblySolver's default accuracy of 1e-4 (the placer
// sets none).
Eigen::VectorXd solveWithOpenSimsAssembler(const Model& model, const ScaleSetup& setup, const MarkerTrajectories& pose) {
    IkTrialOptions options;
    options.tasks = setup.placerTasks;
    const IkTaskBinding bind = bindIkTrial(model, pose, options);
    SimbodySystem sys(model);
    SimTK::State state = sys.updDefaultState();
    sys.setQ(state, model.getDefaultQ());
    SimTK::Assembler assembler(sys.updSystem());
    assembler.setAccuracy(1e-4);
    assembler.setSystemConstraintsWeight(SimTK::Infinity);
    auto* markers = new SimTK::Markers();
    SimTK::Array_<SimTK::String> names;
    SimTK::Array_<SimTK::Vec3> observations;
    for (std::size_t i = 0; i < bind.markerTasks.size(); ++i) {
        const Marker& m = model.markers[bind.markerTasks[i].marker];
        markers->addMarker(m.name, sys.getMobilizedBodyIndex(m.body), SimTK::Vec3(m.location.x(), m.location.y(), m.location.z()),
                           bind.markerTasks[i].weight);
        names.push_back(m.name);
        const Eigen::Vector3d x = pose.xyz.row(0).segment<3>(3 * bind.sourceMarker[i]).transpose();
        observations.push_back(SimTK::Vec3(x.x(), x.y(), x.z()));
    }
    assembler.adoptAssemblyGoal(markers);
    markers->defineObservationOrder(names);
    for (std::size_t j = 0; j < bind.coordinateTasks.size(); ++j) {
        const int c = bind.coordinateTasks[j].coordinate;
        const auto& spec = bind.coordinateTaskSpecs[j];
        const double target = spec.valueType == IkTaskSpec::ValueType::ManualValue ? spec.manualValue : model.coordinates[c].defaultValue;
        assembler.adoptAssemblyGoal(new SimTK::QValue(sys.getCoordinateMobilizer(c), sys.getCoordinateQIndex(c), target),
                                    bind.coordinateTasks[j].weight);
    }
    sys.restrictAssembler(assembler);
    assembler.initialize(state);
    markers->moveAllObservations(observations);
    assembler.assemble();
    assembler.updateFromInternalState(state);
    return sys.getQ(state);
}

// OpenSim's test: marker locations of the output model within 1e-6 m of
// std_subject01_simbody.osim. The markers depend on the static pose, and
// OpenSim's assembler stops short of the optimum along this problem's flat
// directions (the lumbar bending and rotation, which only weight-1 markers
// see), so rtmsk's own, converged pose puts them up to ~9 mm elsewhere.
// Here: (1) with OpenSim's solver (Simbody's Assembler at 1e-4) our scaled
// model's pose and our marker placement give OpenSim's markers; (2) that pose
// is OpenSim's (recovered from its output: its moved markers coincide with
// the measured ones in it); (3) our converged pose is at least as good on the
// placer's own objective.
TEST_F(CaseQ, MarkersEqualOpenSimsWithOpenSimsSolverAndOurPoseFitsAtLeastAsWell) {
    const ScaleSetup setup = readScaleSetup(data(kCaseQ + "subject01_Setup_Scale.xml"));
    const Model standard = loadOsimModel(data(kCaseQ + "std_subject01_simbody.osim"));
    const Model scaledOnly = loadOsimModel((out / "subject01_scaledOnly.osim").string());
    const MarkerTrajectories trial = readTrc(data(kCaseQ + "subject01_static.trc"));
    MarkerTrajectories pose = trial;
    std::vector<int> frames;
    for (int f = 0; f < trial.getNumFrames(); ++f)
        if (trial.time[f] >= 1.0 - 1e-9 && trial.time[f] <= 2.0 + 1e-9) frames.push_back(f);
    ASSERT_EQ(frames.size(), 61u);
    pose.time = Eigen::VectorXd::Constant(1, 1.0);
    pose.xyz = trial.xyz.middleRows(frames.front(), static_cast<Eigen::Index>(frames.size())).colwise().mean();

    const Eigen::VectorXd assembled = solveWithOpenSimsAssembler(scaledOnly, setup, pose);
    IkTrialOptions fit;
    fit.settings.accuracy = 1e-12;
    fit.minMarkers = 0;
    const IkTrialResult recovered = runIkTrial(standard, pose, fit);
    EXPECT_LT(recovered.rmsError[0], 1e-6) << "OpenSim's markers are not the measured ones in one pose";
    Eigen::VectorXd opensims(scaledOnly.getNumCoordinates());
    for (int c = 0; c < opensims.size(); ++c) opensims[c] = recovered.q(0, standard.findCoordinate(scaledOnly.coordinates[c].name));
    const double poseDifference = (assembled - opensims).cwiseAbs().maxCoeff();
    EXPECT_LT(poseDifference, 1e-5);

    const double ourObjective = calcPlacerObjective(scaledOnly, setup, pose, result.staticPose);
    const double assembledObjective = calcPlacerObjective(scaledOnly, setup, pose, assembled);
    EXPECT_LE(ourObjective, assembledObjective);

    const fs::path again = freshDir("q_in_opensims_pose");
    ScaleToolOptions options;
    options.outputDirectory = again.string();
    options.staticPose = assembled;
    writeScaleOutputs(runScaleTool(setup, options), setup, options);
    const Model placed = loadOsimModel((again / "subject01_simbody.osim").string());
    const Model ours = loadOsimModel((out / "subject01_simbody.osim").string());
    ASSERT_EQ(placed.markers.size(), standard.markers.size());
    double worst = 0, worstOwnPose = 0;
    for (const auto& m : standard.markers) {
        const int i = placed.findMarker(m.name);
        ASSERT_GE(i, 0) << m.name;
        EXPECT_EQ(placed.bodies[placed.markers[i].body].name, standard.bodies[m.body].name);
        const double d = (placed.markers[i].location - m.location).cwiseAbs().maxCoeff();
        worst = std::max(worst, d);
        EXPECT_LE(d, 1e-6) << m.name << ": " << placed.markers[i].location.transpose() << " vs " << m.location.transpose();
        worstOwnPose = std::max(worstOwnPose, (ours.markers[ours.findMarker(m.name)].location - m.location).norm());
    }
    std::printf("markers: with OpenSim's solver (pose %.2g rad from OpenSim's, recovered to %.2g m RMS) all %zu within %.3g m of "
                "OpenSim's; placer objective ours %.6f vs OpenSim's solver %.6f; our converged pose's markers within %.2f mm\n",
                poseDifference, recovered.rmsError[0], standard.markers.size(), worst, ourObjective, assembledObjective, 1e3 * worstOwnPose);
}

// Beyond OpenSim's test: what else Model::scale changes. Joint frames and
// translation functions (body poses in ground over random poses), masses, mass
// centres, inertias and each muscle's fibre and tendon lengths, against the
// same standard (which holds 6 significant digits: up to 5e-6 relative).
TEST_F(CaseQ, KinematicsMassesAndMuscleLengthsEqualOpenSims) {
    const Model ours = loadOsimModel((out / "subject01_simbody.osim").string());
    const Model standard = loadOsimModel(data(kCaseQ + "std_subject01_simbody.osim"));
    ASSERT_EQ(ours.getNumCoordinates(), standard.getNumCoordinates());
    KinematicsData ko(ours), ks(standard);
    std::srand(7);
    double worstGround = 0;
    for (int trial = 0; trial < 20; ++trial) {
        Eigen::VectorXd q = ours.getDefaultQ();
        if (trial > 0)
            for (int c = 0; c < q.size(); ++c)
                q[c] += 0.5 * (std::rand() / double(RAND_MAX) - 0.5) * (isTranslation(ours, c) ? 0.2 : 1.0);
        calcPositionKinematics(ours, ko, q, false);
        calcPositionKinematics(standard, ks, q, false);
        for (std::size_t b = 1; b < standard.bodies.size(); ++b) {
            const Transform& xo = ko.X_GB[ours.findBody(standard.bodies[b].name)];
            const Transform& xs = ks.X_GB[b];
            worstGround = std::max({worstGround, (xo.p - xs.p).norm(), (xo.R - xs.R).cwiseAbs().maxCoeff()});
        }
    }
    EXPECT_LE(worstGround, 2e-6);
    double total = 0, worstMass = 0, worstInertia = 0, worstCom = 0;
    for (std::size_t b = 1; b < standard.bodies.size(); ++b) {
        const auto& s = standard.bodies[b];
        const auto& o = ours.bodies[ours.findBody(s.name)];
        total += o.mass;
        worstMass = std::max(worstMass, std::abs(o.mass - s.mass) / s.mass);
        worstInertia = std::max(worstInertia, (o.inertia - s.inertia).cwiseAbs().maxCoeff() / s.inertia.cwiseAbs().maxCoeff());
        worstCom = std::max(worstCom, (o.massCenter - s.massCenter).cwiseAbs().maxCoeff());
    }
    EXPECT_NEAR(total, 72.6, 1e-9);
    EXPECT_LE(worstMass, 1e-5);
    EXPECT_LE(worstInertia, 1e-5);
    EXPECT_LE(worstCom, 1e-6);
    const auto lo = readMuscleLengths((out / "subject01_simbody.osim").string());
    const auto ls = readMuscleLengths(data(kCaseQ + "std_subject01_simbody.osim"));
    ASSERT_EQ(lo.size(), ls.size());
    double worstLength = 0;
    for (const auto& [name, s] : ls) {
        const auto& o = lo.at(name);
        worstLength = std::max({worstLength, std::abs(o.first - s.first) / s.first, std::abs(o.second - s.second) / s.second});
    }
    EXPECT_LE(worstLength, 1e-5);
    std::printf("body poses over 20 poses: worst %.3g (m, rotation entries); masses %.3g, inertias %.3g (relative), mass centres %.3g m; "
                "fibre/tendon lengths of %zu muscles %.3g (relative)\n",
                worstGround, worstMass, worstInertia, worstCom, ls.size(), worstLength);
}

TEST_F(CaseQ, PlacementIsReportedAndEveryOutputWritten) {
    EXPECT_TRUE(result.markersPlaced);
    EXPECT_EQ(result.markersMoved, 39);
    EXPECT_GT(result.placementRms, 0);
    EXPECT_LT(result.placementRms, 0.05);
    for (const char* f : {"subject01_scaledOnly.osim", "subject01_scaleSet_applied.xml", "subject01_simbody.osim", "subject01_static_output.mot"})
        EXPECT_TRUE(fs::exists(out / f)) << f;
    // The scaled-only model loads, and has the subject's mass too.
    const Model scaledOnly = loadOsimModel((out / "subject01_scaledOnly.osim").string());
    double mass = 0;
    for (std::size_t b = 1; b < scaledOnly.bodies.size(); ++b) mass += scaledOnly.bodies[b].mass;
    EXPECT_NEAR(mass, 72.6, 1e-9);
}

// The gait2392 pipeline's own scale setup (its generic model is the one now
// named gait2392_thelen2003muscle.osim). IK of the walking trial on our
// scaled model must fit as well as on the model OpenSim made from this setup.
TEST(ScaleGait2392Pipeline, ScaledModelFitsTheWalkAsWellAsOpenSims) {
    const fs::path out = freshDir("gait2392");
    const ScaleSetup setup = readScaleSetup(data(kGait2392 + "subject01_Setup_Scale.xml"));
    const ScaleToolOptions scaleOptions{out.string(), data("opensim-models/Models/Gait2392_Simbody/gait2392_thelen2003muscle.osim"), "", {}};
    const ScaleToolResult r = runScaleTool(setup, scaleOptions);
    writeScaleOutputs(r, setup, scaleOptions);
    EXPECT_EQ(r.musclesRescaled, 92);
    const IkSetup ik = readIkSetup(data(kGait2392 + "subject01_Setup_IK.xml"));
    const MarkerTrajectories trc = readTrc(data(kGait2392 + "subject01_walk1.trc"));
    IkTrialOptions options;
    options.tasks = ik.tasks;
    options.timeRange = ik.timeRange;
    auto meanRms = [&](const std::string& modelFile) {
        const IkTrialResult res = runIkTrial(loadOsimModel(modelFile), trc, options);
        return res.rmsError.mean();
    };
    const double ours = meanRms((out / "subject01_simbody.osim").string());
    const double opensims = meanRms(data(kGait2392 + "OutputReference/subject01_simbody.osim"));
    const Model a = loadOsimModel((out / "subject01_simbody.osim").string());
    const Model b = loadOsimModel(data(kGait2392 + "OutputReference/subject01_simbody.osim"));
    double worst = 0;
    for (const auto& m : b.markers) worst = std::max(worst, (a.markers[a.findMarker(m.name)].location - m.location).norm());
    std::printf("walk1 IK marker RMS (mean over frames): ours %.2f mm, OpenSim's scaled model %.2f mm; "
                "marker locations vs OpenSim's model: worst %.2f mm\n",
                1e3 * ours, 1e3 * opensims, 1e3 * worst);
    EXPECT_LT(ours, 0.025);
    EXPECT_LE(ours, opensims + 0.5e-3);
    EXPECT_LT(worst, 0.5e-3);
}

TEST(ScaleCommand, RunsTheSetupAndReportsWhatItDid) {
    const fs::path out = freshDir("cli");
    const auto r = test::runCommand(std::string(RTMSK_EXE) + " scale --setup " + data(kCaseQ + "subject01_Setup_Scale.xml") +
                                    " --out-dir " + out.string());
    EXPECT_EQ(r.exitCode, 0) << r.text;
    EXPECT_NE(r.text.find("measurement torso        factor 1.079720"), std::string::npos) << r.text;
    EXPECT_NE(r.text.find("-> 72.600 kg"), std::string::npos) << r.text;
    EXPECT_NE(r.text.find("markers placed: 39 moved"), std::string::npos) << r.text;
    EXPECT_TRUE(fs::exists(out / "subject01_simbody.osim"));
    const auto missing = test::runCommand(std::string(RTMSK_EXE) + " scale --setup " + (out / "none.xml").string());
    EXPECT_EQ(missing.exitCode, 1);
    EXPECT_NE(missing.text.find("none.xml: cannot open file"), std::string::npos) << missing.text;
}

// Issue 36: a setup as OpenSim's GUI writes it, its <model_file> Unassigned,
// runs with --model supplying the generic model (it was refused: "no
// <model_file> in <GenericModelMaker>").
TEST(ScaleCommand, AnUnassignedModelFileIsSuppliedByModel) {
    const fs::path out = freshDir("unassigned");
    std::string setup = test::readText(data(kCaseQ + "subject01_Setup_Scale.xml"));
    const auto replaceAll = [&](const std::string& from, const std::string& to) {
        for (std::size_t at = setup.find(from); at != std::string::npos; at = setup.find(from, at + to.size())) setup.replace(at, from.size(), to);
    };
    replaceAll("<model_file> gait2354_simbody.osim </model_file>", "<model_file>Unassigned</model_file>");
    // The setup now lives elsewhere: its other inputs by their full paths.
    replaceAll("<marker_set_file> gait2354_Scale_MarkerSet.xml", "<marker_set_file> " + data(kCaseQ + "gait2354_Scale_MarkerSet.xml"));
    replaceAll("<marker_file> subject01_static.trc", "<marker_file> " + data(kCaseQ + "subject01_static.trc"));
    ASSERT_NE(setup.find("<model_file>Unassigned</model_file>"), std::string::npos);
    std::ofstream(out / "gui_setup.xml") << setup;
    const auto refused = test::runCommand(std::string(RTMSK_EXE) + " scale --setup " + (out / "gui_setup.xml").string() + " --out-dir " + out.string());
    EXPECT_NE(refused.exitCode, 0);
    EXPECT_NE(refused.text.find("--model"), std::string::npos) << "the refusal says what supplies the model: " << refused.text;
    const auto r = test::runCommand(std::string(RTMSK_EXE) + " scale --setup " + (out / "gui_setup.xml").string() + " --model " +
                                    data(kCaseQ + "gait2354_simbody.osim") + " --out-dir " + out.string());
    EXPECT_EQ(r.exitCode, 0) << r.text;
    EXPECT_NE(r.text.find("-> 72.600 kg"), std::string::npos) << r.text;
    EXPECT_TRUE(fs::exists(out / "subject01_simbody.osim"));
}

TEST(ScaleSetupErrors, NameTheFileAndTheProblem) {
    const fs::path dir = freshDir("errors");
    const fs::path bad = dir / "bad_scale.xml";
    std::ofstream(bad) << "<OpenSimDocument><ScaleTool name=\"x\"><GenericModelMaker><model_file>m.osim</model_file></GenericModelMaker>"
                          "<ModelScaler><scaling_order> measurements sideways </scaling_order></ModelScaler></ScaleTool></OpenSimDocument>";
    try {
        readScaleSetup(bad.string());
        FAIL() << "no error";
    } catch (const std::exception& e) {
        EXPECT_NE(std::string(e.what()).find("bad_scale.xml"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("sideways"), std::string::npos) << e.what();
    }
    // A subject's mass of -72.6 or 0 kg is a typo: named with its line, never the generic masses kept in silence (-1 is OpenSim's "keep").
    for (const char* mass : {"-72.6", "0", "5000"}) {
        const fs::path setup = dir / "mass_scale.xml";
        std::ofstream(setup) << "<OpenSimDocument><ScaleTool name=\"x\">\n<mass>" << mass
                             << "</mass><GenericModelMaker><model_file>m.osim</model_file></GenericModelMaker></ScaleTool></OpenSimDocument>";
        try {
            readScaleSetup(setup.string());
            ADD_FAILURE() << "mass " << mass << " accepted";
        } catch (const std::exception& e) {
            EXPECT_NE(std::string(e.what()).find("mass_scale.xml:2"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("give the subject's mass"), std::string::npos) << e.what();
        }
    }
    const fs::path keep = dir / "keep_scale.xml";
    std::ofstream(keep) << "<OpenSimDocument><ScaleTool name=\"x\"><mass>-1</mass><GenericModelMaker><model_file>m.osim</model_file>"
                           "</GenericModelMaker></ScaleTool></OpenSimDocument>";
    EXPECT_NO_THROW(readScaleSetup(keep.string()));
}

}  // namespace
}  // namespace rtmsk
