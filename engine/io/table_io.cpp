#include "io/table_io.hpp"

#include <filesystem>
#include <cstring>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

#include "common/error.hpp"
#include "common/text.hpp"

namespace rtmsk {

int Table::findColumn(const std::string& label) const {
    for (std::size_t i = 0; i < labels.size(); ++i)
        if (labels[i] == label) return static_cast<int>(i);
    return -1;
}

int Table::requireColumn(const std::string& label, const std::string& file) const {
    const int c = findColumn(label);
    if (c < 0) throw makeError(file, 0, "has no column '" + label + "'");
    return c;
}

namespace {

// The header (key=value ... endheader) into t, and the column labels,
// "time" first; leaves `in` at the first data row.
std::vector<std::string> readHeaderAndLabels(std::ifstream& in, const std::string& path, int& lineNo, Table& t) {
    std::string line;
    bool sawEndHeader = false;
    while (std::getline(in, line)) {
        ++lineNo;
        text::stripCarriageReturn(line);
        const std::string trimmed = text::trim(line);
        if (trimmed == "endheader") {
            sawEndHeader = true;
            break;
        }
        if (lineNo == 1 && trimmed.find('=') == std::string::npos) {
            t.title = trimmed;
            // SIMM files put "name <title>" on a line of its own; keep reading.
            continue;
        }
        // Old OpenSim files state the unit in prose instead of an inDegrees flag.
        if (trimmed == "Angles are in degrees." && !t.header.count("inDegrees")) t.header["inDegrees"] = "yes";
        if (const auto eq = trimmed.find('='); eq != std::string::npos) {
            t.header[text::trim(trimmed.substr(0, eq))] = text::trim(trimmed.substr(eq + 1));
        } else if (!trimmed.empty()) {
            const auto parts = text::splitWhitespace(trimmed);
            if (parts.size() >= 2) t.header[parts[0]] = text::trim(trimmed.substr(parts[0].size()));
        }
    }
    if (!sawEndHeader) throw makeError(path, lineNo, "no 'endheader' line: not an OpenSim .mot/.sto file");
    if (const auto it = t.header.find("inDegrees"); it != t.header.end()) t.inDegrees = it->second == "yes";
    else if (t.header.count("datacolumns")) t.inDegrees = true;  // SIMM motion files are in degrees

    // Column labels: the first non-blank line after the header.
    std::vector<std::string> labels;
    while (std::getline(in, line)) {
        ++lineNo;
        text::stripCarriageReturn(line);
        if (text::isBlank(line)) continue;
        std::vector<std::string_view> fields;
        text::splitRowFields(line, fields);
        labels = text::toStrings(fields);
        while (!labels.empty() && labels.back().empty()) labels.pop_back();
        break;
    }
    if (labels.empty()) throw makeError(path, lineNo, "no column labels after 'endheader'");
    if (labels[0] != "time" && labels[0] != "Time")
        throw makeError(path, lineNo, "first column must be 'time', found '" + labels[0] + "'");
    t.labels.assign(labels.begin() + 1, labels.end());
    return labels;
}

// The data rows after the labels: each non-blank line split into exactly
// ncol whitespace-separated fields and handed to onRow(fields); a row with
// another count is refused, naming the file and line (`what` the fields are).
template <class OnRow>
void forEachDataRow(std::istream& in, const std::string& path, int& lineNo, std::size_t ncol, const char* what, OnRow&& onRow) {
    std::string line;
    std::vector<std::string_view> fields;  // reused: no allocation per row
    while (std::getline(in, line)) {
        ++lineNo;
        text::stripCarriageReturn(line);
        if (text::isBlank(line)) continue;
        text::splitWhitespaceFields(line, fields);
        if (fields.size() != ncol)
            throw makeError(path, lineNo, "row has " + std::to_string(fields.size()) + " " + what + ", the header names " + std::to_string(ncol) + " columns");
        onRow(fields);
    }
}

}  // namespace


Table readTable(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw makeError(path, 0, "cannot open file");
    Table t;
    t.file = path;
    int lineNo = 0;
    const std::vector<std::string> labels = readHeaderAndLabels(in, path, lineNo, t);
    const std::size_t ncol = labels.size();
    std::vector<double> values;
    std::size_t rows = 0;
    forEachDataRow(in, path, lineNo, ncol, "values", [&](const std::vector<std::string_view>& fields) {
        for (const auto& f : fields) {
            double v;
            if (!text::parseDoubleToken(f, v)) throw makeError(path, lineNo, "'" + std::string(f) + "' is not a number");
            if (!std::isfinite(v))
                throw makeError(path, lineNo, "column '" + (values.size() % ncol == 0 ? std::string("time") : labels[values.size() % ncol]) +
                                                  "' holds '" + std::string(f) + "': every value must be a finite number");
            values.push_back(v);
        }
        t.rowLines.push_back(lineNo);
        ++rows;
    });
    t.time.resize(static_cast<Eigen::Index>(rows));
    t.data.resize(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(ncol - 1));
    for (std::size_t r = 0; r < rows; ++r) {
        t.time[static_cast<Eigen::Index>(r)] = values[r * ncol];
        for (std::size_t c = 1; c < ncol; ++c)
            t.data(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c - 1)) = values[r * ncol + c];
    }
    return t;
}

void Table::requireIncreasingTime() const {
    for (Eigen::Index r = 1; r < time.size(); ++r)
        if (!(time[r] > time[r - 1]))
            throw makeError(file, r < static_cast<Eigen::Index>(rowLines.size()) ? rowLines[static_cast<std::size_t>(r)] : 0,
                            "time " + std::to_string(time[r]) + " does not come after the previous row's " + std::to_string(time[r - 1]) +
                                ": times must strictly increase");
}

void writeTable(const std::string& path, const Table& t) {
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (!f) throw makeError(path, 0, "cannot write file");
    std::fprintf(f, "%s\nversion=1\nnRows=%ld\nnColumns=%zu\ninDegrees=%s\n", t.title.empty() ? "rtmsk" : t.title.c_str(),
                 static_cast<long>(t.data.rows()), t.labels.size() + 1, t.inDegrees ? "yes" : "no");
    for (const auto& [k, v] : t.header)
        if (k != "version" && k != "nRows" && k != "nColumns" && k != "inDegrees") std::fprintf(f, "%s=%s\n", k.c_str(), v.c_str());
    std::fprintf(f,
                 "\nUnits are S.I. units (second, meters, Newtons, ...)\n"
                 "If the header above contains a line with 'inDegrees', this indicates whether rotational values "
                 "are in degrees (yes) or radians (no).\n\nendheader\ntime");
    for (const auto& l : t.labels) std::fprintf(f, "\t%s", l.c_str());
    std::fprintf(f, "\n");
    // Each row formatted into one buffer and written at once: "%16.8f" per cell, as OpenSim's tools write.
    std::vector<char> row((static_cast<std::size_t>(t.data.cols()) + 1) * (text::kMaxNumberChars + 1) + 1);
    for (Eigen::Index r = 0; r < t.data.rows(); ++r) {
        char* at = text::formatFixed(row.data(), t.time[r], 8, 16);
        for (Eigen::Index c = 0; c < t.data.cols(); ++c) {
            *at++ = '\t';
            at = text::formatFixed(at, t.data(r, c), 8, 16);
        }
        *at++ = '\n';
        std::fwrite(row.data(), 1, static_cast<std::size_t>(at - row.data()), f);
    }
    if (std::fclose(f) != 0) throw makeError(path, 0, "write failed (disk full?)");
}

QuaternionTable readQuaternionTable(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw makeError(path, 0, "cannot open file");
    QuaternionTable q;
    Table& t = q.table;
    t.file = path;
    int lineNo = 0;
    const std::vector<std::string> labels = readHeaderAndLabels(in, path, lineNo, t);
    if (const auto it = t.header.find("DataType"); it != t.header.end() && it->second != "Quaternion")
        throw makeError(path, 0, "DataType is '" + it->second + "', not Quaternion");
    const std::size_t ncol = labels.size();
    std::vector<double> times;
    forEachDataRow(in, path, lineNo, ncol, "cells", [&](const std::vector<std::string_view>& fields) {
        double time;
        if (!text::parseDoubleToken(fields[0], time) || !std::isfinite(time)) throw makeError(path, lineNo, "'" + std::string(fields[0]) + "' is not a time");
        if (!times.empty() && !(time > times.back()))
            throw makeError(path, lineNo, "time " + std::string(fields[0]) + " does not come after the previous row's: times must strictly increase");
        times.push_back(time);
        for (std::size_t c = 1; c < ncol; ++c) {
            // "w,x,y,z"; NaN in any part marks a sensor without data this frame.
            double v[4];
            std::string_view cell = fields[c];
            for (int k = 0; k < 4; ++k) {
                const auto comma = k < 3 ? cell.find(',') : std::string_view::npos;
                if (k < 3 && comma == std::string_view::npos)
                    throw makeError(path, lineNo, "column '" + labels[c] + "' holds '" + std::string(fields[c]) + "': a quaternion cell is w,x,y,z");
                if (!text::parseDoubleToken(cell.substr(0, comma), v[k]))
                    throw makeError(path, lineNo, "column '" + labels[c] + "' holds '" + std::string(fields[c]) + "': not four numbers");
                if (k < 3) cell.remove_prefix(comma + 1);
            }
            Eigen::Quaterniond quaternion(v[0], v[1], v[2], v[3]);
            const bool missing = std::isnan(v[0]) || std::isnan(v[1]) || std::isnan(v[2]) || std::isnan(v[3]);
            if (!missing) {
                const double norm = quaternion.norm();
                if (!std::isfinite(norm) || !(std::abs(norm - 1) < 0.1))
                    throw makeError(path, lineNo, "column '" + labels[c] + "' holds a quaternion of norm " + std::to_string(norm) + ", not a rotation");
                quaternion.normalize();
            } else {
                quaternion.coeffs().setConstant(std::numeric_limits<double>::quiet_NaN());
            }
            q.orientations.push_back(quaternion);
        }
        t.rowLines.push_back(lineNo);
    });
    if (times.empty()) throw makeError(path, lineNo, "no rows");
    t.time = Eigen::Map<const Eigen::VectorXd>(times.data(), static_cast<Eigen::Index>(times.size()));
    return q;
}

void writeTextFile(const std::string& path, const std::string& text) {
    if (const auto dir = std::filesystem::path(path).parent_path(); !dir.empty()) std::filesystem::create_directories(dir);
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) throw makeError(path, 0, std::string("cannot write: ") + std::strerror(errno));
    const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size();
    if (std::fclose(f) != 0 || !written) throw makeError(path, 0, std::string("cannot write (disk full?): ") + std::strerror(errno));
}

}  // namespace rtmsk
