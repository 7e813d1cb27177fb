#include "io/trc_io.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

#include "common/error.hpp"
#include "common/text.hpp"

namespace rtmsk {

int MarkerTrajectories::findMarker(const std::string& name) const {
    for (std::size_t i = 0; i < names.size(); ++i)
        if (names[i] == name) return static_cast<int>(i);
    return -1;
}

namespace {
double unitScale(const std::string& units, const std::string& path, int line) {
    if (units == "mm") return 1e-3;
    if (units == "cm") return 1e-2;
    if (units == "m") return 1.0;
    throw makeError(path, line, "unknown units '" + units + "' (expected mm, cm or m)");
}
}  // namespace

MarkerTrajectories readTrc(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw makeError(path, 0, "cannot open file");
    MarkerTrajectories m;
    m.sourceFile = path;
    std::string line;
    std::vector<std::string> lines;
    for (int i = 0; i < 5 && std::getline(in, line); ++i) {
        text::stripCarriageReturn(line);
        lines.push_back(line);
    }
    if (lines.size() < 5 || lines[0].rfind("PathFileType", 0) != 0)
        throw makeError(path, 1, "not a TRC file (expected 'PathFileType' and 5 header lines)");
    const auto keys = text::splitWhitespace(lines[1]);
    const auto vals = text::splitWhitespace(lines[2]);
    if (keys.size() != vals.size()) throw makeError(path, 3, "header has " + std::to_string(keys.size()) + " keys but " + std::to_string(vals.size()) + " values");
    int declaredMarkers = -1;
    for (std::size_t i = 0; i < keys.size(); ++i) {
        if (keys[i] == "DataRate") text::parseDoubleToken(vals[i], m.dataRate);
        if (keys[i] == "Units") m.units = vals[i];
        if (keys[i] == "NumMarkers") declaredMarkers = std::atoi(vals[i].c_str());
    }
    if (m.units.empty()) throw makeError(path, 3, "header gives no Units");
    const double scale = unitScale(m.units, path, 3);

    const auto nameFields = text::splitTabs(lines[3]);
    if (nameFields.size() < 2 || nameFields[0] != "Frame#") throw makeError(path, 4, "expected 'Frame#' and 'Time' column titles");
    for (std::size_t i = 2; i < nameFields.size(); ++i)
        if (!nameFields[i].empty()) m.names.push_back(nameFields[i]);
    if (declaredMarkers >= 0 && declaredMarkers != static_cast<int>(m.names.size()))
        throw makeError(path, 4, "header says NumMarkers=" + std::to_string(declaredMarkers) + " but " +
                                     std::to_string(m.names.size()) + " marker names follow");
    const std::size_t expected = 2 + 3 * m.names.size();

    std::vector<double> times, values;
    int lineNo = 5;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    std::vector<std::string_view> fields;  // reused: no allocation per row
    while (std::getline(in, line)) {
        ++lineNo;
        text::stripCarriageReturn(line);
        if (text::isBlank(line)) continue;
        text::splitRowFields(line, fields);
        while (fields.size() > expected && fields.back().empty()) fields.pop_back();
        // Exporters drop the tabs of trailing missing markers; anything else is a broken row.
        if (fields.size() > expected || (expected - fields.size()) % 3 != 0 || fields.size() < 2)
            throw makeError(path, lineNo, "row has " + std::to_string(fields.size()) + " columns, expected " +
                                              std::to_string(expected) + " (Frame#, Time and X/Y/Z for " +
                                              std::to_string(m.names.size()) + " markers)");
        double t;
        if (!text::parseDoubleToken(fields[1], t)) throw makeError(path, lineNo, "time '" + std::string(fields[1]) + "' is not a number");
        if (!std::isfinite(t)) throw makeError(path, lineNo, "time '" + std::string(fields[1]) + "' is not a finite number");
        times.push_back(t);
        for (std::size_t k = 0; k < m.names.size(); ++k) {
            double xyz[3];
            int present = 0;
            for (int a = 0; a < 3; ++a) {
                const std::size_t idx = 2 + 3 * k + a;
                const std::string_view f = idx < fields.size() ? fields[idx] : std::string_view();
                if (f.empty()) {
                    xyz[a] = nan;
                    continue;
                }
                if (!text::parseDoubleToken(f, xyz[a]))
                    throw makeError(path, lineNo, "marker '" + m.names[k] + "': '" + std::string(f) + "' is not a number");
                ++present;
            }
            // NaN is a missing marker, as exporters write it; infinity or a place
            // farther than any lab (over 10 km) is a broken file, refused.
            for (double v : xyz)
                if (std::isinf(v) || std::abs(v * scale) > 1e4)
                    throw makeError(path, lineNo, "marker '" + m.names[k] + "' is at " + text::formatShortest(v) + " " + m.units +
                                                      ": no marker is that far away (a broken file?)");
            // A marker is present only with all three coordinates.
            for (double v : xyz) values.push_back(present == 3 ? v * scale : nan);
        }
    }
    const auto nf = static_cast<Eigen::Index>(times.size());
    const auto nc = static_cast<Eigen::Index>(3 * m.names.size());
    m.time = Eigen::Map<Eigen::VectorXd>(times.data(), nf);
    m.xyz = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(values.data(), nf, nc);
    if (nf == 0) throw makeError(path, lineNo, "no data rows");
    return m;
}

}  // namespace rtmsk

namespace rtmsk {

void writeTrc(const std::string& path, const MarkerTrajectories& m) {
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (!f) throw Error(path + ": cannot be written");
    const int frames = m.getNumFrames();
    const std::size_t n = m.names.size();
    std::fprintf(f, "PathFileType\t4\t(X/Y/Z)\t%s\n", path.c_str());
    std::fprintf(f, "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n");
    std::fprintf(f, "%g\t%g\t%d\t%zu\tm\t%g\t1\t%d\n", m.dataRate, m.dataRate, frames, n, m.dataRate, frames);
    std::fprintf(f, "Frame#\tTime");
    for (const auto& name : m.names) std::fprintf(f, "\t%s\t\t", name.c_str());
    std::fprintf(f, "\n\t");
    for (std::size_t k = 0; k < n; ++k) std::fprintf(f, "\tX%zu\tY%zu\tZ%zu", k + 1, k + 1, k + 1);
    std::fprintf(f, "\n\n");
    for (int r = 0; r < frames; ++r) {
        std::fprintf(f, "%d\t%.9g", r + 1, m.time[r]);
        for (Eigen::Index c = 0; c < m.xyz.cols(); ++c) {
            const double v = m.xyz(r, c);
            if (std::isfinite(v)) std::fprintf(f, "\t%.9g", v);
            else std::fprintf(f, "\t");
        }
        std::fprintf(f, "\n");
    }
    if (std::fclose(f) != 0) throw Error(path + ": write failed");
}

}  // namespace rtmsk
