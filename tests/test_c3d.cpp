// C3D reading against OpenSim's CI-verified conversions of walking2.c3d and
// walking5.c3d (case F of the data manifest): markers as TRC, plate wrenches
// at the plate centre and at the centre of pressure, and analog channels.
// The references are down-sampled, so each of their rows is matched to our
// sample at the same time.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "io/c3d_io.hpp"
#include "common/error.hpp"
#include "io/table_io.hpp"
#include "io/trc_io.hpp"
#include "test_support.hpp"

using namespace rtmsk;
using namespace rtmsk::test;

namespace {

const char* kShared = "opensim-core/OpenSim/Tests/shared/";
const char* kStd = "opensim-core/OpenSim/Common/Test/std_";

struct Case {
    const char* name;
    int markers, frames;
};
const Case kCases[] = {{"walking2", 44, 1249}, {"walking5", 40, 1103}};

int sampleAt(double t, double rate) { return static_cast<int>(std::lround(t * rate)); }

// Largest |ours - reference| over all rows and the 18 plate columns of a
// std_*grfs.sto table; `atCop` selects the centre-of-pressure form.
double worstPlateDifference(const C3dTrial& trial, const Table& ref, bool atCop) {
    double worst = 0;
    for (int r = 0; r < ref.time.size(); ++r) {
        const int s = sampleAt(ref.time[r], trial.getAnalogRate());
        for (std::size_t p = 0; p < trial.plates.size(); ++p) {
            const C3dPlateSample w = calcPlateSample(trial.plates[p], trial.analog.row(s));
            const std::string n = std::to_string(p + 1);
            const Eigen::Vector3d point = atCop ? w.centerOfPressure : trial.plates[p].center;
            const Eigen::Vector3d moment = atCop ? w.freeTorque : w.momentAtCenter;
            for (int a = 0; a < 3; ++a) {
                const std::string axis = std::to_string(a + 1);
                worst = std::max(worst, std::abs(w.force[a] - ref.data(r, ref.requireColumn("f" + n + "_" + axis, "std"))));
                worst = std::max(worst, std::abs(point[a] - ref.data(r, ref.requireColumn("p" + n + "_" + axis, "std"))));
                worst = std::max(worst, std::abs(moment[a] - ref.data(r, ref.requireColumn("m" + n + "_" + axis, "std"))));
            }
        }
    }
    return worst;
}

}  // namespace

TEST(C3d, MarkersEqualOpenSimsConversion) {
    for (const Case& c : kCases) {
        const C3dTrial trial = readC3d(data(std::string(kShared) + c.name + ".c3d"));
        const MarkerTrajectories ref = readTrc(data(std::string(kStd) + c.name + "_markers.trc"));
        EXPECT_EQ(trial.getNumFrames(), c.frames) << c.name;
        EXPECT_DOUBLE_EQ(trial.pointRate, 250.0);
        EXPECT_EQ(trial.pointUnits, "mm");
        ASSERT_EQ(trial.markerNames, ref.names) << c.name;
        ASSERT_EQ(static_cast<int>(trial.markerNames.size()), c.markers);
        // The reference TRC holds 5 significant digits, so each of its values
        // is exact to half a unit in its last digit; the tolerance adds
        // OpenSim's own 1e-4 mm for the single-precision arithmetic behind it.
        double worstInLastDigits = 0;
        int missingAgree = 0;
        for (int r = 0; r < ref.getNumFrames(); ++r) {
            const int f = sampleAt(ref.time[r], trial.pointRate);
            ASSERT_LT(f, trial.getNumFrames());
            EXPECT_NEAR(trial.getFrameTime(f), ref.time[r], 1e-9);
            for (int k = 0; k < 3 * c.markers; ++k) {
                const double ours = trial.markers(f, k), theirs = ref.xyz(r, k) * 1000.0;
                ASSERT_EQ(std::isnan(ours), std::isnan(theirs)) << c.name << " frame " << f << " column " << k;
                if (std::isnan(ours)) {
                    ++missingAgree;
                    continue;
                }
                const double lastDigit = theirs == 0 ? 1e-4 : std::pow(10.0, std::floor(std::log10(std::abs(theirs))) - 4);
                worstInLastDigits = std::max(worstInLastDigits, (std::abs(ours - theirs) - 1e-4) / lastDigit);
            }
        }
        std::printf("%s: %d reference frames, worst marker difference less 1e-4 mm: %.3f units of the reference's 5th "
                    "significant digit (limit 0.5), %d missing values agree\n",
                    c.name, ref.getNumFrames(), worstInLastDigits, missingAgree);
        EXPECT_LE(worstInLastDigits, 0.5);
        EXPECT_GT(missingAgree, 0);
    }
}

TEST(C3d, PlateWrenchesEqualOpenSimsAtOriginAndCentreOfPressure) {
    for (const Case& c : kCases) {
        const C3dTrial trial = readC3d(data(std::string(kShared) + c.name + ".c3d"));
        ASSERT_EQ(trial.plates.size(), 2u);
        EXPECT_DOUBLE_EQ(trial.getAnalogRate(), 2000.0);
        const Table origin = readTable(data(std::string(kStd) + c.name + "_grfs.sto"));
        const Table cop = readTable(data(std::string("opensim-core/OpenSim/Common/Test/std_cop_") + c.name + "_grfs.sto"));
        const double worstOrigin = worstPlateDifference(trial, origin, false);
        const double worstCop = worstPlateDifference(trial, cop, true);
        std::printf("%s: plates at origin worst %.2e, at centre of pressure worst %.2e (N, mm, N mm; limit 1e-6)\n", c.name,
                    worstOrigin, worstCop);
        // The references carry 8 decimals; OpenSim's own test uses sqrt(eps).
        EXPECT_LT(worstOrigin, 1e-6);
        EXPECT_LT(worstCop, 1e-6);
    }
}

TEST(C3d, AnalogChannelsEqualOpenSims) {
    for (const Case& c : kCases) {
        const C3dTrial trial = readC3d(data(std::string(kShared) + c.name + ".c3d"));
        const Table ref = readTable(data(std::string(kStd) + c.name + "_analog.sto"));
        double worst = 0, largest = 0;
        for (int r = 0; r < ref.time.size(); ++r) {
            const int s = sampleAt(ref.time[r], trial.getAnalogRate());
            for (std::size_t col = 0; col < ref.labels.size(); ++col) {
                const auto it = std::find(trial.analogLabels.begin(), trial.analogLabels.end(), ref.labels[col]);
                ASSERT_NE(it, trial.analogLabels.end()) << ref.labels[col];
                const double ours = trial.analog(s, it - trial.analogLabels.begin());
                worst = std::max(worst, std::abs(ours - ref.data(r, static_cast<Eigen::Index>(col))));
                largest = std::max(largest, std::abs(ours));
            }
        }
        std::printf("%s: analog worst difference %.2e (largest value %.0f; limit 1e-9 relative)\n", c.name, worst, largest);
        EXPECT_LT(worst, 1e-9 * largest);
    }
}

TEST(C3d, DecFloatsDecode) {
    // VAX F-floating 1.0 is the longword 0x00004080, stored as bytes 80 40 00 00.
    const unsigned char one[4] = {0x80, 0x40, 0x00, 0x00};
    EXPECT_EQ(decodeDecFloat(one), 1.0f);
    // -2.5 = -0.625 * 2^2: exponent 130, fraction .01 after the hidden bit.
    const unsigned char minusTwoAndHalf[4] = {0x20, 0xC1, 0x00, 0x00};
    EXPECT_EQ(decodeDecFloat(minusTwoAndHalf), -2.5f);
}

TEST(C3d, BadFilesAreRefusedWithTheirName) {
    const auto dir = std::filesystem::temp_directory_path();
    const std::string notC3d = (dir / "rtmsk_not.c3d").string();
    std::ofstream(notC3d) << std::string(600, 'x');
    try {
        readC3d(notC3d);
        FAIL() << "accepted a file that is not C3D";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(notC3d), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("not a C3D file"), std::string::npos) << e.what();
    }
    // A real file cut short: the data section cannot hold the frames announced.
    const std::string source = data(std::string(kShared) + "walking2.c3d");
    const std::string cut = (dir / "rtmsk_cut.c3d").string();
    std::filesystem::copy_file(source, cut, std::filesystem::copy_options::overwrite_existing);
    std::filesystem::resize_file(cut, std::filesystem::file_size(source) / 2);
    try {
        readC3d(cut);
        FAIL() << "accepted a truncated file";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
    }
    EXPECT_THROW(readC3d((dir / "rtmsk_absent.c3d").string()), Error);
}
