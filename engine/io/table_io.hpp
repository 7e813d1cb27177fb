#pragma once
// OpenSim .mot/.sto tables: the version-1 header (key=value ... endheader),
// and the older SIMM header (datacolumns / datarows / range / name).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <map>
#include <string>
#include <vector>

namespace rtmsk {

struct Table {
    std::string title;                          // first header line ("Coordinates", ...)
    std::map<std::string, std::string> header;  // key=value pairs, as read
    bool inDegrees = false;
    std::vector<std::string> labels;  // data column labels, without "time"
    Eigen::VectorXd time;
    Eigen::MatrixXd data;  // rows = time samples, cols = labels
    std::string file;           // where it was read from, for messages
    std::vector<int> rowLines;  // line of each row in that file

    // Refuses times that do not strictly increase, naming the file and line.
    void requireIncreasingTime() const;

    int findColumn(const std::string& label) const;
    // Index of the column, or an error naming the file and the missing label.
    int requireColumn(const std::string& label, const std::string& fileForMessages) const;
};

// A table of OpenSim's kind from its parts: the title, the labels, a time per row and rows x labels of data.
inline Table makeTable(std::string title, std::vector<std::string> labels, Eigen::VectorXd time, Eigen::MatrixXd data) {
    Table t;
    t.title = std::move(title);
    t.labels = std::move(labels);
    t.time = std::move(time);
    t.data = std::move(data);
    return t;
}

// Every cell must be a finite number: NaN or Inf is refused with file and line.
Table readTable(const std::string& path);

// An OpenSense orientation table (DataType=Quaternion): per row and sensor a
// unit quaternion from the cell "w,x,y,z" (normalised as OpenSim does;
// all NaN where the sensor has no data). `table` holds header, labels, time.
struct QuaternionTable {
    Table table;
    std::vector<Eigen::Quaterniond> orientations;  // row-major: rows x labels
    const Eigen::Quaterniond& at(Eigen::Index row, std::size_t column) const {
        return orientations[static_cast<std::size_t>(row) * table.labels.size() + column];
    }
};
QuaternionTable readQuaternionTable(const std::string& path);

// Writes the OpenSim 4 "version=1" layout that OpenSim's readers accept.
void writeTable(const std::string& path, const Table& table);

// Writes `text` to `path`, creating its folder; throws naming the file when it cannot.
void writeTextFile(const std::string& path, const std::string& text);

}  // namespace rtmsk
