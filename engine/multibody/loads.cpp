#include "multibody/loads.hpp"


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

}  // namespace rtmsk
