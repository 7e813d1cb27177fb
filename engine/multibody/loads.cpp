#include "multibody/loads.hpp"

#include <cmath>

namespace rtmsk {

AppliedLoad makePlateLoad(int body, const Eigen::Vector3d& origin, const Eigen::Vector3d& force, const Eigen::Vector3d& moment) {
    AppliedLoad l;
    l.body = body;
    l.force = force;
    l.hasPoint = true;
    l.point = origin;
    l.torque = moment;
    return l;
}

CenterOfPressure calcCenterOfPressure(const Eigen::Vector3d& origin, const Eigen::Vector3d& F, const Eigen::Vector3d& M,
                                      double minVerticalForce, const CenterOfPressure& previous) {
    CenterOfPressure cop;
    if (!(std::abs(F.y()) >= minVerticalForce)) {
        cop.point = previous.valid || previous.point != Eigen::Vector3d::Zero() ? previous.point : origin;
        return cop;
    }
    // M = r x F + T e_y with r = (rx, 0, rz) on the plate surface.
    const double rx = M.z() / F.y(), rz = -M.x() / F.y();
    cop.point = origin + Eigen::Vector3d(rx, 0.0, rz);
    cop.freeTorque = M.y() - (rz * F.x() - rx * F.z());
    cop.valid = true;
    return cop;
}

}  // namespace rtmsk
