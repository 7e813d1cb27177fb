// File readers and writers: TRC units and blanks, both .mot header styles,
// and a written .mot that reads back with OpenSim's layout.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/error.hpp"
#include "parsers/setup/ik_setup.hpp"
#include "io/table_io.hpp"
#include "io/trc_io.hpp"
#include "test_support.hpp"

using namespace rtmsk;
using namespace rtmsk::test;

namespace {
std::string writeTemp(const std::string& name, const std::string& content) {
    const auto path = (std::filesystem::temp_directory_path() / ("rtmsk_io_" + name)).string();
    std::ofstream(path) << content;
    return path;
}
}  // namespace

TEST(Trc, MillimetresBecomeMetresAndBlanksBecomeNaN) {
    const std::string text =
        "PathFileType\t4\t(X/Y/Z)\tt.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n100\t100\t2\t2\tmm\n"
        "Frame#\tTime\tA\t\t\tB\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n"
        "1\t0.00\t1000\t2000\t3000\t\t\t\n"
        "2\t0.01\t1\t2\t3\t4\t5\n";  // B lacks Z: the whole marker counts as missing
    EXPECT_THROW(readTrc(writeTemp("partial.trc", text)), Error);  // 7 fields: not whole markers
    std::string fixed = text;
    fixed.replace(fixed.find("4\t5\n"), 4, "\t\t\n");
    const MarkerTrajectories m = readTrc(writeTemp("blank.trc", fixed));
    ASSERT_EQ(m.names.size(), 2u);
    EXPECT_EQ(m.getNumFrames(), 2);
    EXPECT_DOUBLE_EQ(m.xyz(0, 0), 1.0);
    EXPECT_DOUBLE_EQ(m.xyz(0, 2), 3.0);
    EXPECT_TRUE(std::isnan(m.xyz(0, 3)));
    EXPECT_DOUBLE_EQ(m.xyz(1, 1), 0.002);
    EXPECT_TRUE(std::isnan(m.xyz(1, 5)));
}

TEST(Trc, SharedFilesInMetresAndMillimetres) {
    const MarkerTrajectories m = readTrc(data("opensim-core/Applications/IK/tests/resources/subject01_synthetic_marker_data.trc"));
    EXPECT_EQ(m.units, "m");
    EXPECT_EQ(m.names.size(), 31u);
    EXPECT_EQ(m.getNumFrames(), 73);
    EXPECT_NEAR(m.xyz(0, 0), 0.67076, 1e-12);
    const MarkerTrajectories mm = readTrc(data("opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1.trc"));
    EXPECT_EQ(mm.units, "mm");
    EXPECT_EQ(mm.names.size(), 41u);
    EXPECT_EQ(mm.getNumFrames(), 151);
    EXPECT_LT(mm.xyz.col(1).maxCoeff(), 2.5);  // metres now
}

TEST(Mot, Version1AndSimmHeaders) {
    const Table v1 = readTable(data("opensim46/caseJ/subject01_walk1_ik.mot"));
    EXPECT_TRUE(v1.inDegrees);
    EXPECT_EQ(v1.labels.size(), 23u);
    EXPECT_EQ(v1.time.size(), 121);
    const Table simm = readTable(data("opensim-models/Pipelines/Gait2392_Simbody/OutputReference/subject01_walk1_ik.mot"));
    EXPECT_TRUE(simm.inDegrees);
    EXPECT_EQ(simm.header.count("datacolumns"), 1u);
    EXPECT_EQ(simm.time.size(), 211);
    EXPECT_GE(simm.findColumn("pelvis_tx"), 0);
    EXPECT_GE(simm.findColumn("knee_angle_r"), 0);
    const Table grf = readTable(data("opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1_grf.mot"));
    EXPECT_EQ(grf.time.size(), 1501);
    EXPECT_EQ(grf.labels.size(), 18u);
}

TEST(Mot, WrittenFileHasOpenSimLayoutAndReadsBack) {
    Table t;
    t.title = "Coordinates";
    t.inDegrees = true;
    t.labels = {"a", "b"};
    t.time = Eigen::Vector2d(0.0, 0.01);
    t.data.resize(2, 2);
    t.data << 1.5, -2.25, 3.125, 1e-9;
    const std::string path = writeTemp("out.mot", "");
    writeTable(path, t);
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string text = ss.str();
    for (const char* key : {"Coordinates\n", "version=1\n", "nRows=2\n", "nColumns=3\n", "inDegrees=yes\n", "endheader\ntime\ta\tb\n"})
        EXPECT_NE(text.find(key), std::string::npos) << key;
    const Table back = readTable(path);
    EXPECT_EQ(back.labels, t.labels);
    EXPECT_TRUE(back.data.isApprox(t.data, 1e-8));
}

TEST(IkSetupFile, ReadsOpenSimSetupWithExternalTaskSet) {
    const IkSetup s = readIkSetup(data("opensim-core/Applications/IK/tests/resources/subject01_Setup_InverseKinematics.xml"));
    EXPECT_EQ(s.toolName, "subject01");
    EXPECT_DOUBLE_EQ(s.accuracy, 1e-5);
    EXPECT_DOUBLE_EQ(s.constraintWeight, 10.0);
    ASSERT_TRUE(s.timeRange.has_value());
    EXPECT_DOUBLE_EQ(s.timeRange->first, 0.4);
    EXPECT_TRUE(s.reportMarkerLocations);
    EXPECT_FALSE(s.reportErrors);
    EXPECT_EQ(s.tasks.size(), 31u);
    EXPECT_TRUE(std::filesystem::exists(s.modelFile));
    const IkSetup j = readIkSetup(data("opensim-models/Pipelines/Gait2392_Simbody/subject01_Setup_IK.xml"));
    int coordinateTasks = 0;
    for (const auto& t : j.tasks) coordinateTasks += t.kind == IkTaskSpec::Kind::Coordinate;
    EXPECT_EQ(coordinateTasks, 4);
    EXPECT_DOUBLE_EQ(j.constraintWeight, 20.0);
}

#include <clocale>
#include <cstring>
#include <cmath>

#include "common/text.hpp"

// Every reader's number parser (std::from_chars, no locale): what strtod
// accepted in a data file it accepts, whole tokens only.
TEST(NumberTokens, ParseAsTheFilesNeedWhateverTheLocale) {
    const char* german = std::setlocale(LC_NUMERIC, "de_DE.UTF-8");  // "1,5" is a number there for strtod; not for us
    double v = 0;
    EXPECT_TRUE(rtmsk::text::parseDoubleToken("1.5", v));
    EXPECT_EQ(v, 1.5);
    EXPECT_TRUE(rtmsk::text::parseDoubleToken("+2", v));
    EXPECT_EQ(v, 2.0);
    EXPECT_TRUE(rtmsk::text::parseDoubleToken("-3.25e2", v));
    EXPECT_EQ(v, -325.0);
    EXPECT_TRUE(rtmsk::text::parseDoubleToken("0.1", v));
    EXPECT_EQ(v, 0.1);  // correctly rounded, as strtod
    for (const char* inf : {"inf", "Infinity", "INF"}) {
        EXPECT_TRUE(rtmsk::text::parseDoubleToken(inf, v)) << inf;
        EXPECT_TRUE(std::isinf(v) && v > 0) << inf;
    }
    EXPECT_TRUE(rtmsk::text::parseDoubleToken("-inf", v));
    EXPECT_TRUE(std::isinf(v) && v < 0);
    EXPECT_TRUE(rtmsk::text::parseDoubleToken("NaN", v));
    EXPECT_TRUE(std::isnan(v));
    EXPECT_TRUE(rtmsk::text::parseDoubleToken("1e400", v));
    EXPECT_TRUE(std::isinf(v));
    EXPECT_TRUE(rtmsk::text::parseDoubleToken("1e-400", v));
    EXPECT_EQ(v, 0.0);
    for (const char* bad : {"", "+", "++1", "1.5x", "abc", "1,5", " 1", "1 ", "--1"})
        EXPECT_FALSE(rtmsk::text::parseDoubleToken(bad, v)) << "'" << bad << "'";
    if (german) std::setlocale(LC_NUMERIC, "C");
}

// The writers' number formatting (std::to_chars) against printf, which OpenSim
// files were written with: "%16.8f" character for character, and the
// shortest form reading back as exactly the value, as "%.17g" does.
TEST(NumberTokens, FormattingMatchesPrintfAndRoundTrips) {
    std::vector<double> values = {0.0, -0.0, 1.0, -1.0, 0.1, 1e-9, -1e-9, 123456789.123456789, 1e300, -1e300, 5e-324, 0.5e-8,
                                  0.15e-7, 2.5, 1e16, M_PI, -M_E, INFINITY, -INFINITY, NAN};
    std::uint64_t bits = 0x9E3779B97F4A7C15ull;
    for (int k = 0; k < 20000; ++k) {
        bits ^= bits << 13, bits ^= bits >> 7, bits ^= bits << 17;
        double v;
        std::memcpy(&v, &bits, 8);
        values.push_back(std::isfinite(v) && std::abs(v) < 1e30 ? v : static_cast<double>(static_cast<std::int64_t>(bits)) * 1e-12);
    }
    char ours[rtmsk::text::kMaxNumberChars + 1], theirs[rtmsk::text::kMaxNumberChars + 1];
    for (double v : values) {
        *rtmsk::text::formatFixed(ours, v, 8, 16) = '\0';
        std::snprintf(theirs, sizeof theirs, "%16.8f", v);
        ASSERT_STREQ(ours, theirs) << v;
        *rtmsk::text::formatShortest(ours, v) = '\0';
        double back = 0;
        ASSERT_TRUE(rtmsk::text::parseDoubleToken(ours, back)) << ours;
        if (std::isnan(v)) EXPECT_TRUE(std::isnan(back));
        else EXPECT_EQ(std::memcmp(&back, &v, 8), 0) << ours;  // bit for bit, the sign of zero too
    }
}
