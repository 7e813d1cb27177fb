#pragma once
// Loads applied to the model's bodies, and a force plate's raw output turned
// into one, for inverse dynamics on and off the real-time path. (A plate's
// centre of pressure is the drivers' business: rtmsk/driver_lab.hpp.)
#include <Eigen/Core>

namespace rtmsk {

// One load on one body at one instant. Vectors are given in the frames named
// by the body indices (0 = ground); the ID solver expresses them in ground.
struct AppliedLoad {
    int body = -1;
    int forceFrame = 0, pointFrame = 0;
    Eigen::Vector3d force = Eigen::Vector3d::Zero();
    bool hasPoint = false;               // else the force acts at the body origin
    Eigen::Vector3d point = Eigen::Vector3d::Zero();
    Eigen::Vector3d torque = Eigen::Vector3d::Zero();
};

// A force plate's raw output: force and moment about the plate origin, both
// in ground. Applying F at the origin plus that moment is mechanically the
// same as F at the centre of pressure plus the free torque, without ever
// forming the (noisy, undefined at low load) centre of pressure.
AppliedLoad makePlateLoad(int body, const Eigen::Vector3d& plateOriginG, const Eigen::Vector3d& forceG,
                          const Eigen::Vector3d& momentAboutOriginG);

}  // namespace rtmsk
