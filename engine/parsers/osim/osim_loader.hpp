#pragma once
// Reads OpenSim .osim files, both the 4.x layout (format 40000 and later:
// BodySet/JointSet, PhysicalOffsetFrames, sockets) and the older layouts
// (10901, 20302/20303, 30000: joints nested in bodies).
#include <string>
#include <vector>

#include "multibody/model.hpp"

namespace rtmsk {

struct LoadReport {
    // One line per kind of element that was read but does not affect
    // kinematics (geometry, muscles, contact, ...), or that is left out.
    std::vector<std::string> warnings;
};

// Throws rtmsk::Error naming file, line and element for anything it cannot
// represent exactly: a kinematic element it does not support is never ignored.
Model loadOsimModel(const std::string& path, LoadReport* report = nullptr);
Model loadOsimModelFromString(const std::string& xml, const std::string& nameForMessages,
                              LoadReport* report = nullptr);

}  // namespace rtmsk
