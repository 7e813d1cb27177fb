#pragma once
// What every driver of a lab device does the same way: map the lab's axes to
// the model's (the `axes` option) and turn a plate's measurement into the
// ABI's load (force, point, torque about that point, in model axes, the load
// the ground applies to the subject). Header-only, on Eigen.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace rtmsk::plugins {

// "x,z,-y" -> the rotation taking lab coordinates to model coordinates: row k
// says which signed lab axis is the model's axis k. "x,z,-y" turns a Z-up lab
// into OpenSim's Y-up.
inline Eigen::Matrix3d parseAxes(const std::string& text) {
    Eigen::Matrix3d r = Eigen::Matrix3d::Zero();
    std::stringstream in(text);
    std::string item;
    int row = 0;
    while (std::getline(in, item, ',')) {
        while (!item.empty() && item.front() == ' ') item.erase(0, 1);
        while (!item.empty() && item.back() == ' ') item.pop_back();
        double sign = 1;
        if (!item.empty() && (item[0] == '-' || item[0] == '+')) sign = item[0] == '-' ? -1 : 1, item.erase(0, 1);
        if (row > 2 || item.size() != 1 || item[0] < 'x' || item[0] > 'z')
            throw std::invalid_argument("axes='" + text + "': expected three signed lab axes such as x,z,-y");
        r(row++, item[0] - 'x') = sign;
    }
    if (row != 3 || std::abs(r.determinant() - 1.0) > 1e-12)
        throw std::invalid_argument("axes='" + text + "' is not a rotation (each axis once, right-handed)");
    return r;
}

// A plate's axes in the lab (columns; C3D's convention: x from corner 2 to
// corner 1, y toward corner 1 from corner 4, z into the floor) and its
// surface centre, the mean of its corners, from FORCE_PLATFORM:CORNERS or a
// device's description of the same. False when the corners are degenerate.
inline bool calcPlateFrame(const std::array<Eigen::Vector3d, 4>& c, Eigen::Matrix3d& plateToLab, Eigen::Vector3d& center) {
    center = (c[0] + c[1] + c[2] + c[3]) / 4.0;
    const Eigen::Vector3d x = c[0] - c[1], z = x.cross(c[0] - c[3]), y = z.cross(x);
    if (x.norm() == 0 || z.norm() == 0) return false;
    plateToLab.col(0) = x.normalized();
    plateToLab.col(1) = y.normalized();
    plateToLab.col(2) = z.normalized();
    return true;
}

// A plate's reading in the lab frame, metres, as C3D readers (ezc3d,
// OpenSim's C3DFileAdapter) report it: the ground's reaction on the subject
// (upward while standing: walking2.c3d's plates read +715 N along the lab's
// up axis in stance) and its moment about the surface centre.
struct PlateMeasurement {
    Eigen::Vector3d force, momentAtCenter, center, normal;  // normal: the plate's z axis in the lab
};

// Writes the ABI's 9 values. The point is the centre of pressure while the
// plate carries more than minLoad newtons along its normal, otherwise the
// centre; the torque is the moment about that point, so the wrench is exact
// either way. That reading already is the ABI's load on the subject: no sign change.
inline void calcPlateLoad(const PlateMeasurement& m, const Eigen::Matrix3d& labToModel, double minLoad, double out[9]) {
    Eigen::Vector3d point = m.center;
    const double normalForce = m.force.dot(m.normal);
    if (std::abs(normalForce) > minLoad) point = m.center + m.normal.cross(m.momentAtCenter) / normalForce;
    const Eigen::Vector3d torque = m.momentAtCenter + (m.center - point).cross(m.force);
    const Eigen::Vector3d f = labToModel * m.force, x = labToModel * point, t = labToModel * torque;
    for (int a = 0; a < 3; ++a) {
        out[a] = f[a];
        out[3 + a] = x[a];
        out[6 + a] = t[a];
    }
}

}  // namespace rtmsk::plugins
