#pragma once
// Helpers shared by the tests: where the shared data is, and OpenSim table
// columns mapped onto model coordinates.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "multibody/model.hpp"
#include "io/table_io.hpp"

namespace rtmsk::test {

// RTMSK_DATA, else ../shared/data beside the project. Missing data is a
// failure, never a skip: a green run must mean the references were checked.
inline std::string dataDir() {
    const char* env = std::getenv("RTMSK_DATA");
    const std::string dir = env && *env ? env : RTMSK_DEFAULT_DATA;
    if (!std::filesystem::is_directory(dir)) {
        ADD_FAILURE() << "shared validation data not found at '" << dir << "' (set RTMSK_DATA)";
        throw std::runtime_error("no data");
    }
    return dir;
}

// A command's exit code and what it printed (stdout and stderr).
struct CommandOutput {
    int exitCode;
    std::string text;
};
inline CommandOutput runCommand(const std::string& command) {
    std::FILE* p = popen((command + " 2>&1").c_str(), "r");
    std::string text;
    char buf[4096];
    while (p && std::fgets(buf, sizeof buf, p)) text += buf;
    const int status = p ? pclose(p) : -1;
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, text};
}

// A whole file as text ("" if it cannot be read).
inline std::string readText(const std::string& path) {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

inline std::string data(const std::string& relative) {
    const std::string path = dataDir() + "/" + relative;
    if (!std::filesystem::exists(path)) {
        ADD_FAILURE() << "missing data file " << path;
        throw std::runtime_error("no data file");
    }
    return path;
}

// q of one row of an OpenSim coordinates table, in model units. Rotational
// coordinates are converted from degrees when the file says so; coupled ones
// (Rajagopal's knee beta) are stored in their own units by OpenSim.
inline Eigen::VectorXd qFromRow(const Model& model, const Table& table, int row) {
    Eigen::VectorXd q = model.getDefaultQ();
    for (int c = 0; c < model.getNumCoordinates(); ++c) {
        const int col = table.findColumn(model.coordinates[c].name);
        if (col < 0) continue;
        double v = table.data(row, col);
        if (table.inDegrees && model.coordinates[c].motionType == MotionType::Rotational) v *= M_PI / 180.0;
        q[c] = v;
    }
    return q;
}

inline int nearestRow(const Eigen::VectorXd& time, double t, double tolerance = 1.5e-3) {
    int best = -1;
    double bestDt = tolerance;
    for (int i = 0; i < time.size(); ++i)
        if (std::abs(time[i] - t) <= bestDt) bestDt = std::abs(time[i] - t), best = i;
    return best;
}

inline bool isTranslation(const Model& model, int c) {
    return model.coordinates[c].motionType == MotionType::Translational;
}

// Per named column of an OpenSim table: RMS and largest |ours - reference|
// over its rows (ours: one column per name, the same rows), worst RMS first.
struct ColumnAgreement {
    std::string name;
    double rms = 0, max = 0;
};
inline std::vector<ColumnAgreement> compareColumns(const Table& reference, const std::vector<std::string>& names, const Eigen::MatrixXd& ours) {
    std::vector<ColumnAgreement> out;
    for (std::size_t j = 0; j < names.size(); ++j) {
        const Eigen::VectorXd d = ours.col(static_cast<Eigen::Index>(j)) - reference.data.col(reference.requireColumn(names[j], reference.file));
        out.push_back({names[j], std::sqrt(d.squaredNorm() / static_cast<double>(d.size())), d.cwiseAbs().maxCoeff()});
    }
    std::sort(out.begin(), out.end(), [](const ColumnAgreement& a, const ColumnAgreement& b) { return a.rms > b.rms; });
    return out;
}

// A report figure a person can read: the texts asked for are there, and no
// two horizontal texts overlap nor leave the figure, each taken as a box of
// 12 px sans-serif at 6.6 px a character (an average Latin glyph; the
// figures place their labels with 7).
inline void expectLegibleSvg(const std::string& path, const std::vector<std::string>& required) {
    const std::string svg = readText(path);
    ASSERT_FALSE(svg.empty()) << path;
    std::smatch size;
    ASSERT_TRUE(std::regex_search(svg, size, std::regex("<svg[^>]* width=\"([0-9.]+)\" height=\"([0-9.]+)\""))) << path;
    const double width = std::stod(size[1]), height = std::stod(size[2]);
    struct Box {
        double a, b, top, bottom;
        std::string text;
    };
    std::vector<Box> boxes;
    std::string all;
    const std::regex textElement("<text x=\"([-0-9.e]+)\" y=\"([-0-9.e]+)\"([^>]*)>(.*?)</text>");
    for (std::sregex_iterator i(svg.begin(), svg.end(), textElement), end; i != end; ++i) {
        const std::string attributes = (*i)[3], content = std::regex_replace((*i)[4].str(), std::regex("<[^>]*>"), "");
        all += content + "\n";
        if (attributes.find("rotate") != std::string::npos) continue;  // axis titles along the edges
        const double x = std::stod((*i)[1]), y = std::stod((*i)[2]), w = 6.6 * static_cast<double>(content.size());
        const double a = attributes.find("\"end\"") != std::string::npos ? x - w : attributes.find("\"middle\"") != std::string::npos ? x - w / 2 : x;
        boxes.push_back({a, a + w, y - 10, y + 2, content});
    }
    for (const std::string& r : required) EXPECT_NE(all.find(r), std::string::npos) << path << ": no text '" << r << "'";
    for (std::size_t i = 0; i < boxes.size(); ++i) {
        EXPECT_TRUE(boxes[i].a >= 0 && boxes[i].b <= width && boxes[i].top >= 0 && boxes[i].bottom <= height)
            << path << ": '" << boxes[i].text << "' leaves the figure";
        for (std::size_t j = 0; j < i; ++j)
            EXPECT_FALSE(boxes[i].a < boxes[j].b && boxes[j].a < boxes[i].b && boxes[i].top < boxes[j].bottom && boxes[j].top < boxes[i].bottom)
                << path << ": '" << boxes[i].text << "' overlaps '" << boxes[j].text << "'";
    }
}

}  // namespace rtmsk::test
