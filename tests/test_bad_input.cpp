// Bad input must produce a clear error naming the file, the line and the
// element, never a crash or silent garbage.
#include <gtest/gtest.h>

#include <tuple>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "cases.hpp"
#include "common/error.hpp"
#include "algorithm/inverse_dynamics.hpp"
#include "algorithm/static_optimization.hpp"
#include "multibody/geometry_path.hpp"
#include "tools/ik_tool.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "test_support.hpp"

using namespace rtmsk;
using namespace rtmsk::test;

namespace {

std::string writeTemp(const std::string& name, const std::string& content) {
    const auto path = (std::filesystem::temp_directory_path() / ("rtmsk_test_" + name)).string();
    std::ofstream(path) << content;
    return path;
}

// The message of the rtmsk::Error that fn throws.
template <class F>
std::string errorOf(F fn) {
    try {
        fn();
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error thrown)";
}

std::string replaceOnce(std::string s, const std::string& from, const std::string& to) {
    const auto pos = s.find(from);
    EXPECT_NE(pos, std::string::npos) << from;
    return s.replace(pos, from.size(), to);
}

int lineOf(const std::string& text, const std::string& needle) {
    const auto pos = text.find(needle);
    return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n'));
}

}  // namespace

TEST(BadOsim, TruncatedFileNamesFileAndLine) {
    const std::string full = readText(data(kCaseA.model));
    const std::string path = writeTemp("truncated.osim", full.substr(0, full.size() / 2));
    const std::string msg = errorOf([&] { loadOsimModel(path); });
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("malformed XML"), std::string::npos) << msg;
    EXPECT_NE(msg.find(":"), std::string::npos) << msg;
}

TEST(BadOsim, GarbledNumberNamesElementAndLine) {
    const std::string full = readText(data(kCaseA.model));
    const std::string bad = replaceOnce(full, "<mass>11.37517129</mass>", "<mass>11.3x7</mass>");
    const std::string path = writeTemp("garbled.osim", bad);
    const std::string msg = errorOf([&] { loadOsimModel(path); });
    EXPECT_NE(msg.find(path + ":" + std::to_string(lineOf(bad, "11.3x7"))), std::string::npos) << msg;
    EXPECT_NE(msg.find("<mass>"), std::string::npos) << msg;
    EXPECT_NE(msg.find("not a number"), std::string::npos) << msg;
}

TEST(BadOsim, UnknownJointTypeIsRefusedByName) {
    const std::string full = readText(data(kCaseJ.model));
    std::string bad = replaceOnce(full, "<CustomJoint name=", "<HingeJointX name=");
    bad = replaceOnce(bad, "</CustomJoint>", "</HingeJointX>");
    const std::string path = writeTemp("unknown_joint.osim", bad);
    const std::string msg = errorOf([&] { loadOsimModel(path); });
    EXPECT_NE(msg.find("HingeJointX"), std::string::npos) << msg;
    EXPECT_NE(msg.find("not supported"), std::string::npos) << msg;
    EXPECT_NE(msg.find(path + ":" + std::to_string(lineOf(bad, "<HingeJointX"))), std::string::npos) << msg;
}

TEST(BadOsim, UnknownFunctionAndConstraintAreRefusedByName) {
    const std::string full = readText(data(kCaseL.model));
    const std::string badFn = replaceOnce(replaceOnce(full, "<SimmSpline>", "<GCVSplineX>"), "</SimmSpline>", "</GCVSplineX>");
    const std::string msgFn = errorOf([&] { loadOsimModel(writeTemp("unknown_fn.osim", badFn)); });
    EXPECT_NE(msgFn.find("GCVSplineX"), std::string::npos) << msgFn;

    const std::string badC = replaceOnce(replaceOnce(full, "<CoordinateCouplerConstraint", "<WeldConstraint"),
                                         "</CoordinateCouplerConstraint>", "</WeldConstraint>");
    const std::string msgC = errorOf([&] { loadOsimModel(writeTemp("unknown_constraint.osim", badC)); });
    EXPECT_NE(msgC.find("WeldConstraint"), std::string::npos) << msgC;
    EXPECT_NE(msgC.find("not supported"), std::string::npos) << msgC;
}

TEST(BadOsim, UnknownBodyReferenceIsNamed) {
    const std::string full = readText(data(kCaseA.model));
    const std::string bad = replaceOnce(full, "<parent_body>pelvis</parent_body>", "<parent_body>pelvsi</parent_body>");
    const std::string msg = errorOf([&] { loadOsimModel(writeTemp("unknown_body.osim", bad)); });
    EXPECT_NE(msg.find("unknown body 'pelvsi'"), std::string::npos) << msg;
}

// Wrap objects and PathWraps: each mistake is refused with the file's line
// and the element's name, a shape we do not compute leaves its paths out with a warning.
TEST(BadOsim, WrapObjectsAndPathWrapsNameWhatIsWrong) {
    const std::string full = readText(data("opensim-core/Applications/Analyze/tests/resources/arm26.osim"));
    auto refusal = [&](const std::string& name, const std::string& from, const std::string& to, const std::string& expected) {
        const std::string bad = replaceOnce(full, from, to);
        const std::string path = writeTemp(name, bad);
        const std::string msg = errorOf([&] { loadOsimModel(path); });
        EXPECT_NE(msg.find(expected), std::string::npos) << msg;
        EXPECT_NE(msg.find(path + ":"), std::string::npos) << msg;
    };
    refusal("wrap_quadrant.osim", "<quadrant>-y</quadrant>", "<quadrant>up</quadrant>", "wrap object 'BIClonghh': quadrant 'up'");
    refusal("wrap_radius.osim", "<radius>0.016</radius>", "<radius>-0.016</radius>", "wrap object 'TRI': its radius must be a positive number");
    refusal("wrap_dimensions.osim", "<dimensions> 0.035 0.02 0.02</dimensions>", "<dimensions> 0.035 0 0.02</dimensions>",
            "wrap object 'TRIlonghh': its dimensions must be a positive number");
    refusal("wrap_reference.osim", "<wrap_object>BIClonghh</wrap_object>", "<wrap_object>BIClong_hh</wrap_object>",
            "path of 'BIClong' wraps over 'BIClong_hh', which no body's WrapObjectSet holds");
    refusal("wrap_method.osim", "<method>hybrid</method>", "<method>fastest</method>", "wrap method 'fastest' is not hybrid, midpoint or axial");
    refusal("wrap_range.osim", "<range> 2 3</range>", "<range> 2</range>", "a PathWrap's <range> needs 2 numbers");
    refusal("wrap_range_far.osim", "<range> 2 3</range>", "<range> 2 30</range>", "PathWrap <range> 2 30 is not two point numbers of its 9 points");
    refusal("wrap_range_huge.osim", "<range> 2 3</range>", "<range> 2 1e300</range>", "no value of a model is that large");
    refusal("wrap_range_fraction.osim", "<range> 2 3</range>", "<range> 2 2.5</range>", "is not two point numbers");
    refusal("wrap_twice.osim", "<WrapCylinder name=\"TRI\">", "<WrapCylinder name=\"TRIlongglen\">", "a second wrap object named 'TRIlongglen'");
    // A shape we do not compute: the paths over it are left out, with a warning naming it.
    std::string obst = replaceOnce(full, "<WrapCylinder name=\"TRI\">", "<WrapCylinderObst name=\"TRI\">");
    const auto end = obst.find("</WrapCylinder>", obst.find("<WrapCylinderObst name=\"TRI\">"));
    ASSERT_NE(end, std::string::npos);
    obst.replace(end, 15, "</WrapCylinderObst>");
    LoadReport report;
    const Model model = loadOsimModelFromString(obst, "obst.osim", &report);
    EXPECT_LT(model.findPath("TRIlat"), 0);
    EXPECT_GE(model.findPath("BIClong"), 0);
    bool warned = false;
    for (const auto& w : report.warnings) warned |= w.find("WrapCylinderObst") != std::string::npos;
    EXPECT_TRUE(warned);
}

TEST(BadOsim, ForceWarningsNameWhatIsNotModelledOncePerType) {
    // gait2392's ForceSet holds muscles only: all of it is modelled, so nothing is said.
    LoadReport plain;
    loadOsimModel(data(kCaseJ.model), &plain);
    for (const auto& w : plain.warnings) EXPECT_EQ(w.find("force:"), std::string::npos) << w;
    // Two forces of a type rtmsk does not model: named once, with what it means.
    const std::string full = readText(data(kCaseJ.model));
    const std::string extra = "<objects><HuntCrossleyForce name=\"heel_contact\"/><HuntCrossleyForce name=\"toe_contact\"/>";
    const std::string withContact = replaceOnce(full, "<ForceSet name=\"forceset\">\n\t\t\t<objects>", "<ForceSet name=\"forceset\">\n\t\t\t" + extra);
    LoadReport report;
    loadOsimModelFromString(withContact, "contact.osim", &report);
    int contactWarnings = 0;
    for (const auto& w : report.warnings)
        if (w.find("HuntCrossleyForce") != std::string::npos) {
            ++contactWarnings;
            EXPECT_NE(w.find("'heel_contact'"), std::string::npos) << w;
            EXPECT_NE(w.find("inverse dynamics and static optimisation do without it"), std::string::npos) << w;
        }
    EXPECT_EQ(contactWarnings, 1);
}

TEST(BadTrc, WrongColumnCountNamesLine) {
    const std::string full = readText(data("opensim-core/Applications/IK/tests/resources/subject01_synthetic_marker_data.trc"));
    // Drop the last value of the 8th line (the 2nd data row).
    std::istringstream in(full);
    std::string out, line;
    for (int n = 1; std::getline(in, line); ++n) {
        if (n == 8) line = line.substr(0, line.rfind('\t'));
        out += line + "\n";
    }
    const std::string path = writeTemp("wrong_columns.trc", out);
    const std::string msg = errorOf([&] { readTrc(path); });
    EXPECT_NE(msg.find(path + ":8:"), std::string::npos) << msg;
    EXPECT_NE(msg.find("columns"), std::string::npos) << msg;
}

TEST(BadTrc, UnknownUnitsAndNonNumbers) {
    const std::string head =
        "PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n100\t100\t1\t1\tinch\n"
        "Frame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n";
    EXPECT_NE(errorOf([&] { readTrc(writeTemp("units.trc", head + "1\t0\t1\t2\t3\n")); }).find("unknown units 'inch'"), std::string::npos);
    std::string mm = head;
    mm.replace(mm.find("inch"), 4, "mm");
    const std::string msg = errorOf([&] { readTrc(writeTemp("nan.trc", mm + "1\t0\t1\tabc\t3\n")); });
    EXPECT_NE(msg.find(":6:"), std::string::npos) << msg;
    EXPECT_NE(msg.find("'abc' is not a number"), std::string::npos) << msg;
    // An infinite time, and a marker farther than any lab (issue 37), each with its line; NaN stays a missing marker.
    const std::string inf = errorOf([&] { readTrc(writeTemp("inf_time.trc", mm + "1\tinf\t1\t2\t3\n")); });
    EXPECT_NE(inf.find(":6: time 'inf' is not a finite number"), std::string::npos) << inf;
    const std::string far = errorOf([&] { readTrc(writeTemp("far.trc", mm + "1\t0\t1e300\t2\t3\n")); });
    EXPECT_NE(far.find(":6: marker 'A' is at 1e+300 mm"), std::string::npos) << far;
    EXPECT_TRUE(std::isnan(readTrc(writeTemp("nan_marker.trc", mm + "1\t0\tNaN\tNaN\tNaN\n")).xyz(0, 0)));
}

TEST(BadMot, RowWithWrongCountNamesLine) {
    const std::string t = "Coordinates\nversion=1\ninDegrees=yes\nendheader\ntime\ta\tb\n0\t1\t2\n0.1\t1\n";
    const std::string msg = errorOf([&] { readTable(writeTemp("bad.mot", t)); });
    EXPECT_NE(msg.find(":7:"), std::string::npos) << msg;
    EXPECT_NE(errorOf([&] { readTable(writeTemp("noheader.mot", "time\ta\n0\t1\n")); }).find("endheader"), std::string::npos);
}

TEST(BadIk, MarkerSetThatDoesNotMatchTheModel) {
    const Model model = loadOsimModel(data(kCaseL.model));
    const MarkerTrajectories trc = readTrc(data("opensim-core/Applications/IK/tests/resources/subject01_synthetic_marker_data.trc"));
    const std::string msg = errorOf([&] { runIkTrial(model, trc, IkTrialOptions{}); });
    EXPECT_NE(msg.find("no marker is both in the model"), std::string::npos) << msg;
}

TEST(BadIk, TimeRangeOutsideTheData) {
    const Model model = loadOsimModel(data(kCaseA.model));
    const MarkerTrajectories trc = readTrc(data("opensim-core/Applications/IK/tests/resources/subject01_synthetic_marker_data.trc"));
    IkTrialOptions o;
    o.timeRange = std::pair{5.0, 6.0};
    EXPECT_NE(errorOf([&] { runIkTrial(model, trc, o); }).find("no frame lies in the time range"), std::string::npos);
}

TEST(NanMarkers, DropOutOfTheirFrameOnly) {
    const Model model = loadOsimModel(data(kCaseA.model));
    MarkerTrajectories trc = readTrc(data("opensim-core/Applications/IK/tests/resources/subject01_synthetic_marker_data.trc"));
    const IkTrialResult clean = runIkTrial(model, trc, IkTrialOptions{});
    const int dropped = trc.findMarker("R.Heel");
    for (int f = 10; f < 20; ++f) trc.xyz.block<1, 3>(f, 3 * dropped).setConstant(NAN);
    const IkTrialResult holed = runIkTrial(model, trc, IkTrialOptions{});
    EXPECT_EQ(holed.countUnconverged(), 0);
    int task = -1;
    for (std::size_t i = 0; i < holed.markerNames.size(); ++i)
        if (holed.markerNames[i] == "R.Heel") task = static_cast<int>(i);
    ASSERT_GE(task, 0);
    for (int f = 10; f < 20; ++f) EXPECT_TRUE(std::isnan(holed.markerError(f, task)));
    EXPECT_TRUE(std::isfinite(holed.markerError(9, task)));
    // Synthetic markers are redundant: losing one barely moves the solution (< 0.5 deg).
    EXPECT_LT((holed.q - clean.q).cwiseAbs().maxCoeff(), 0.5 * M_PI / 180);
    EXPECT_TRUE(holed.q.allFinite());
}

// ---- inverse dynamics inputs -------------------------------------------------
#include "trial/external_loads.hpp"
#include "tools/id_tool.hpp"
#include "parsers/setup/analyze_setup.hpp"

namespace {
const char* kGrfXml = "opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1_grf.xml";
const char* kGrfMot = "opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1_grf.mot";
}  // namespace

TEST(BadId, GrfFileMissingAColumnTheXmlNames) {
    const Model model = loadOsimModel(data(kCaseJ.model));
    const ExternalLoadsSpec spec = readExternalLoads(data(kGrfXml));
    Table grf = readTable(data(kGrfMot));
    const int col = grf.findColumn("1_ground_force_vy");
    ASSERT_GE(col, 0);
    grf.labels[col] = "1_ground_force_VY_renamed";
    const std::string msg = errorOf([&] { ExternalLoads(&model, spec, grf); });
    EXPECT_NE(msg.find("1_ground_force_v"), std::string::npos) << msg;
    EXPECT_NE(msg.find("matches 2 columns"), std::string::npos) << msg;
    EXPECT_NE(msg.find(data(kGrfXml) + ":"), std::string::npos) << msg;  // names the XML and the ExternalForce line
}

TEST(BadId, BodyNameThatDoesNotExist) {
    const std::string xml = replaceOnce(readText(data(kGrfXml)), "<applied_to_body> calcn_l </applied_to_body>",
                                        "<applied_to_body> calcn_left </applied_to_body>");
    const std::string path = writeTemp("grf_bad_body.xml", xml);
    ExternalLoadsSpec spec = readExternalLoads(path);
    spec.dataFile = data(kGrfMot);
    const Model model = loadOsimModel(data(kCaseJ.model));
    const std::string msg = errorOf([&] { ExternalLoads(&model, spec, readTable(spec.dataFile)); });
    EXPECT_NE(msg.find("body 'calcn_left'"), std::string::npos) << msg;
    EXPECT_NE(msg.find(path + ":" + std::to_string(lineOf(xml, "<ExternalForce name=\"ExternalForce_2\""))), std::string::npos) << msg;
}

TEST(BadId, TimeRangeOutsideTheData) {
    const Model model = loadOsimModel(data(kCaseJ.model));
    const Table ik = readTable(data(kCaseJ.opensim46Ik));
    const std::string msg = errorOf([&] { runInverseDynamicsTool(model, ik, nullptr, 6.0, std::pair{7.0, 8.0}, "ik.mot"); });
    EXPECT_NE(msg.find("lies outside the coordinate data"), std::string::npos) << msg;
    // Loads that do not cover the frames needed are refused too.
    const ExternalLoadsSpec spec = readExternalLoads(data(kGrfXml));
    Table grf = readTable(data(kGrfMot));
    const int keep = 300;  // 0.5 s of 600 Hz data
    grf.time.conservativeResize(keep);
    grf.data.conservativeResize(keep, Eigen::NoChange);
    const ExternalLoads shortLoads(&model, spec, grf);
    const std::string msg2 = errorOf([&] { runInverseDynamicsTool(model, ik, &shortLoads, 6.0, std::pair{0.4, 1.6}, "ik.mot"); });
    EXPECT_NE(msg2.find("the external loads [0, 0.4983] s, but inverse dynamics needs loads at every frame it solves"), std::string::npos) << msg2;
}

// The filter's padding is the tool's business: without a time range the
// data's own range is solved, and loads that cover less are named by the
// unpadded ranges and their overlap, with the --time-range that works.
TEST(BadId, LoadsShorterThanTheCoordinatesNameTheOverlapNotThePadding) {
    const Model model = loadOsimModel(data(kCaseJ.model));
    const Table ik = readTable(data("opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1_ik.mot"));  // 0.5-4.0 s
    const ExternalLoads loads(&model, readExternalLoads(data(kGrfXml)), readTable(data(kGrfMot)));     // 0-2.5 s
    const std::string msg = errorOf([&] { runInverseDynamicsTool(model, ik, &loads, 6.0, std::nullopt, "ik.mot"); });
    EXPECT_NE(msg.find("the coordinates cover [0.5, 4] s and the external loads [0, 2.5] s"), std::string::npos) << msg;
    EXPECT_NE(msg.find("give --time-range 0.5,2.5 (their overlap)"), std::string::npos) << msg;
    EXPECT_EQ(msg.find("-1.2"), std::string::npos) << "names a padded range: " << msg;
    // And with that range it runs, every frame within the data.
    const IdResult r = runInverseDynamicsTool(model, ik, &loads, 6.0, std::pair{0.5, 2.5}, "ik.mot");
    EXPECT_GE(r.time[0], 0.5 - 1e-6);
    EXPECT_LE(r.time[r.time.size() - 1], 2.5 + 1e-6);
}

// ---- Issue 11, items 8-11 and 14: files that once crashed or passed as garbage.
#include <chrono>

#include "io/c3d_io.hpp"
#include "parsers/setup/external_loads_setup.hpp"
#include "parsers/setup/id_setup.hpp"
#include "parsers/setup/ik_setup.hpp"

TEST(BadXml, NoRootElementIsAnErrorInEveryReader) {
    for (const char* content : {"<?xml version=\"1.0\"?>\n", "<?xml version=\"1.0\"?>\n<!-- only a comment -->\n", ""}) {
        const std::string path = writeTemp("rootless.xml", content);
        for (const auto& read : std::vector<std::function<void()>>{[&] { readExternalLoads(path); }, [&] { readIkSetup(path); },
                                                                   [&] { readIkTaskSet(path); }, [&] { readIdSetup(path); },
                                                                   [&] { loadOsimModel(path); }}) {
            const std::string msg = errorOf(read);
            EXPECT_NE(msg.find(path + ":"), std::string::npos) << msg;
            EXPECT_NE(msg.find("no root element"), std::string::npos) << msg;
        }
    }
}

TEST(BadC3d, NoPointsAndNoAnalogChannelsIsAnError) {
    std::string bytes = readText(data("opensim-core/OpenSim/Tests/shared/walking2.c3d"));
    for (int i = 2; i < 6; ++i) bytes[static_cast<std::size_t>(i)] = 0;  // header words 2 and 3: points, analog samples
    const std::string path = writeTemp("empty.c3d", bytes);
    const std::string msg = errorOf([&] { readC3d(path); });
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("no points and no analog channels"), std::string::npos) << msg;
}

TEST(BadOsim, NanOrInfInAnyNumberIsRefusedWithItsLine) {
    const std::string full = readText(data(kCaseA.model));
    for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
             {"<inertia_xx>0.10423309</inertia_xx>", "<inertia_xx>nan</inertia_xx>"},
             {"<gravity> 0 -9.80665 0</gravity>", "<gravity> 0 -inf 0</gravity>"},
             {"<axis>0 0 1</axis>", "<axis>0 NaN 1</axis>"},
             {"<mass>11.37517129</mass>", "<mass>Infinity</mass>"}}) {
        const std::string bad = replaceOnce(full, from, to);
        const std::string path = writeTemp("nan.osim", bad);
        const std::string msg = errorOf([&] { loadOsimModel(path); });
        EXPECT_NE(msg.find(path + ":" + std::to_string(lineOf(bad, to))), std::string::npos) << to << ": " << msg;
        EXPECT_NE(msg.find("must be a finite number"), std::string::npos) << msg;
    }
}

TEST(BadMot, NanCellAndTimesThatDoNotIncreaseNameFileAndLine) {
    const std::string mot = readText(data(kCaseJ.opensim46Ik));
    const auto header = mot.find("endheader");
    const auto firstRow = mot.find('\n', mot.find('\n', header) + 1) + 1;
    const auto secondRow = mot.find('\n', firstRow) + 1;
    {
        std::string bad = mot;
        const auto tab = bad.find('\t', firstRow) + 1;
        bad.replace(tab, bad.find('\t', tab) - tab, "nan");
        const std::string path = writeTemp("nan.mot", bad);
        const std::string msg = errorOf([&] { readTable(path); });
        EXPECT_NE(msg.find(path + ":" + std::to_string(lineOf(bad, bad.substr(firstRow, 20)))), std::string::npos) << msg;
        EXPECT_NE(msg.find("must be a finite number"), std::string::npos) << msg;
    }
    {
        // The second row repeats the first row's time.
        std::string bad = mot;
        bad.replace(secondRow, bad.find('\t', secondRow) - secondRow, bad.substr(firstRow, bad.find('\t', firstRow) - firstRow));
        const std::string path = writeTemp("backwards.mot", bad);
        const Model model = loadOsimModel(data(kCaseJ.model));
        const std::string msg = errorOf([&] { runInverseDynamicsTool(model, readTable(path), nullptr, 6.0, std::nullopt, path); });
        EXPECT_NE(msg.find(path + ":"), std::string::npos) << msg;
        EXPECT_NE(msg.find("times must strictly increase"), std::string::npos) << msg;
    }
}

// Loading is linear in the model's size: a chain 8x longer takes about 8x
// as long (quadratic would be 64x). A ratio, not a time, so machine speed
// does not matter; best of three, so noise does not either.
namespace {
std::string makeChain(int bodies) {
    std::ostringstream s;
    s << "<?xml version=\"1.0\"?>\n<OpenSimDocument Version=\"40000\"><Model name=\"chain\"><BodySet><objects>\n";
    for (int b = 0; b < bodies; ++b)
        s << "<Body name=\"b" << b << "\"><mass>1</mass><mass_center>0 0 0</mass_center><inertia>1 1 1 0 0 0</inertia></Body>\n";
    s << "</objects></BodySet><JointSet><objects>\n";
    for (int b = 0; b < bodies; ++b)
        s << "<PinJoint name=\"j" << b << "\"><socket_parent_frame>p" << b << "</socket_parent_frame><socket_child_frame>c" << b
          << "</socket_child_frame><coordinates><Coordinate name=\"q" << b << "\"/></coordinates><frames><PhysicalOffsetFrame name=\"p" << b
          << "\"><socket_parent>" << (b ? "/bodyset/b" + std::to_string(b - 1) : std::string("/ground"))
          << "</socket_parent><translation>0 0.1 0</translation></PhysicalOffsetFrame><PhysicalOffsetFrame name=\"c" << b
          << "\"><socket_parent>/bodyset/b" << b << "</socket_parent></PhysicalOffsetFrame></frames></PinJoint>\n";
    s << "</objects></JointSet><MarkerSet><objects>\n";
    for (int b = 0; b < bodies; b += 10) s << "<Marker name=\"m" << b << "\"><socket_parent_frame>/bodyset/b" << b << "</socket_parent_frame></Marker>\n";
    s << "</objects></MarkerSet></Model></OpenSimDocument>\n";
    return s.str();
}
double bestLoadSeconds(const std::string& text, int bodies) {
    double best = 1e9;
    for (int k = 0; k < 3; ++k) {
        const auto t0 = std::chrono::steady_clock::now();
        const Model m = loadOsimModelFromString(text, "chain.osim");
        best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        EXPECT_EQ(static_cast<int>(m.bodies.size()), bodies + 1);
    }
    return best;
}
}  // namespace

TEST(ModelLoading, ScalesLinearlyWithTheNumberOfBodies) {
    const int small = 3000, large = 24000;
    const double a = bestLoadSeconds(makeChain(small), small), b = bestLoadSeconds(makeChain(large), large);
    std::printf("chain of %d bodies: %.3f s; %d bodies: %.3f s; ratio %.1f (linear 8, quadratic 64)\n", small, a, large, b, b / a);
    EXPECT_LT(b / a, 20.0);
}

// Every public calc*/solve* checks its arguments' sizes at entry
// (common/check.hpp): a vector made for another model is refused, naming the
// function, the argument and both sizes, before anything is read past it.
TEST(BadArguments, WrongSizesAtAnAlgorithmsEntryAreNamed) {
    const Model model = loadOsimModel(data(kCaseJ.model));
    const int nq = model.getNumCoordinates();
    const Eigen::VectorXd q = model.getDefaultQ(), shortQ = Eigen::VectorXd::Zero(nq - 1);
    KinematicsData kin(model);
    EXPECT_EQ(errorOf([&] { calcPositionKinematics(model, kin, shortQ, false); }),
              "calcPositionKinematics: q has " + std::to_string(nq - 1) + " entries where " + std::to_string(nq) +
                  " are expected (it was made for another model or problem?)");
    InverseDynamicsData id(model);
    EXPECT_NE(errorOf([&] { calcInverseDynamics(model, id, q, shortQ, q, {}); }).find("calcInverseDynamics: qdot has"), std::string::npos);
    calcPositionKinematics(model, kin, q, true);
    Eigen::VectorXd momentArms(nq + 2);
    EXPECT_NE(errorOf([&] { calcPathLengthAndMomentArms(model, model.paths.front(), kin, q, momentArms); }).find("calcPathLengthAndMomentArms: momentArms has"),
              std::string::npos);
    Eigen::Matrix3Xd J(3, nq - 1);
    EXPECT_NE(errorOf([&] { calcStationJacobian(model, kin, 1, Eigen::Vector3d::Zero(), J); }).find("calcStationJacobian: J (columns)"), std::string::npos);
    std::vector<MarkerTask> tasks;
    for (int m = 0; m < 5; ++m) tasks.push_back({m, 1.0});
    const IkProblem problem(model, tasks, {}, IkSettings{});
    IkWorkspace ws(problem);
    EXPECT_NE(errorOf([&] { solveIkFrame(problem, ws, Eigen::Matrix3Xd::Zero(3, 4), Eigen::VectorXd()); }).find("solveIkFrame: observations"),
              std::string::npos);
    const StaticOptimizationProblem so(model, {}, {});
    StaticOptimizationWorkspace sows(so);
    Eigen::VectorXd x(so.getNumActuators()), forces(so.getNumActuators());
    EXPECT_NE(errorOf([&] { solveStaticOptimization(so, sows, q, q, shortQ, x, forces); }).find("solveStaticOptimization: tau has"), std::string::npos);
}

// Values finite but beyond anything physical (issue 37): a joint's location of
// 1e308 m, a mass of 1e300 kg, a coordinate of 1e300 deg in a motion file are
// each refused with their file and line, before they turn every frame's
// result into NaN; and a NaN result is never written with exit 0.
TEST(BadValues, HugeFiniteNumbersAreRefusedWithTheirLine) {
    const std::string full = readText(data(kCaseA.model));
    for (const auto& [from, to, expected] : std::vector<std::tuple<std::string, std::string, std::string>>{
             {"<location_in_parent> 0 0 0</location_in_parent>", "<location_in_parent> 1e308 0 0</location_in_parent>", "no value of a model is that large"},
             {"<location_in_parent> 0 0 0</location_in_parent>", "<location_in_parent> 0 2e9 0</location_in_parent>",
              "no length, angle or inertia of a body is that large"},
             {"<mass>11.37517129</mass>", "<mass>1e300</mass>", "no value of a model is that large"}}) {
        const std::string bad = replaceOnce(full, from, to);
        const std::string path = writeTemp("huge.osim", bad);
        const std::string msg = errorOf([&] { loadOsimModel(path); });
        EXPECT_NE(msg.find(path + ":" + std::to_string(lineOf(bad, to))), std::string::npos) << to << ": " << msg;
        EXPECT_NE(msg.find(expected), std::string::npos) << msg;
    }
    // One cell of the coordinates at 1e300: rtmsk id's preparation refuses it by line.
    const Model model = loadOsimModel(data(kCaseJ.model));
    Table q = readTable(data(kCaseJ.opensim46Ik));
    const int knee = q.findColumn("knee_angle_r");
    ASSERT_GE(knee, 0);
    q.data(40, knee) = 1e300;
    const std::string msg = errorOf([&] { runInverseDynamicsTool(model, q, nullptr, 6, std::nullopt, q.file); });
    EXPECT_NE(msg.find(q.file + ":" + std::to_string(q.rowLines[40])), std::string::npos) << msg;
    EXPECT_NE(msg.find("coordinate 'knee_angle_r' is 1e+300"), std::string::npos) << msg;
}

// rtmsk so (issue 37): an SO setup's NaN convergence criterion or -1
// iterations is refused with its line, though our solver needs neither.
TEST(BadSo, NonsenseOptimizerSettingsAreRefusedWithTheirLine) {
    const std::string full = readText(data("opensim46/caseJ_so/subject01_Setup_SO.xml"));
    for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
             {"<optimizer_convergence_criterion>0.0001<", "<optimizer_convergence_criterion>-1<"},
             {"<optimizer_max_iterations>100<", "<optimizer_max_iterations>-1<"},
             {"<optimizer_max_iterations>100<", "<optimizer_max_iterations>2.5<"}}) {
        const std::string bad = replaceOnce(full, from, to);
        const std::string copy = writeTemp("so_setup.xml", bad);
        const std::string msg = errorOf([&] { readStaticOptimizationSetup(copy); });
        EXPECT_NE(msg.find(copy + ":" + std::to_string(lineOf(bad, to))), std::string::npos) << to << ": " << msg;
    }
    // NaN is refused by every number reader already.
    const std::string nan = writeTemp("so_nan.xml", replaceOnce(full, "<optimizer_convergence_criterion>0.0001<", "<optimizer_convergence_criterion>nan<"));
    EXPECT_NE(errorOf([&] { readStaticOptimizationSetup(nan); }).find("must be a finite number"), std::string::npos);
}
