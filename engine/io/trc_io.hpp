#pragma once
// TRC marker files (mm, cm or m; converted to metres). A blank or missing
// marker value becomes NaN, which IK treats as "marker absent this frame".
#include <Eigen/Core>
#include <string>
#include <vector>

namespace rtmsk {

struct MarkerTrajectories {
    std::string sourceFile;
    std::vector<std::string> names;
    double dataRate = 0;
    std::string units;      // as written in the file
    Eigen::VectorXd time;   // s
    Eigen::MatrixXd xyz;    // frames x (3 * markers), metres

    int getNumFrames() const { return static_cast<int>(time.size()); }
    int findMarker(const std::string& name) const;
};

MarkerTrajectories readTrc(const std::string& path);
// Writes the layout OpenSim reads (PathFileType 4, (X/Y/Z)), in metres; NaN as blank cells.
void writeTrc(const std::string& path, const MarkerTrajectories& markers);

}  // namespace rtmsk
