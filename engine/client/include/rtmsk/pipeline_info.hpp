#pragma once
// The labels of a running pipeline's frames, and their encoding in the
// "info" segment (PipelineInfo followed by parents and text; see
// frame_layout.hpp). The supervisor encodes, every reader decodes, with
// these two functions only, so the two sides cannot disagree on the order.
#include <cstdint>
#include <string>
#include <vector>

#include "rtmsk/frame_layout.hpp"

namespace rtmsk::pipeline {

struct Labels {
    std::string modelName, modelFile;
    std::vector<std::string> coordinates, coordinateUnits;  // q, qd, qdd columns ("rad" or "m")
    std::vector<std::string> forces, forceUnits;            // tau columns (OpenSim's ID labels; "N m" or "N")
    std::vector<std::string> joints;                        // jointMoment / jointCenter triples
    std::vector<int> jointParent;                           // -1 = ground
    std::vector<std::string> markers;                       // marker tasks, in Field::Markers order
    std::vector<std::string> plateBodies;                   // per plate
    std::vector<std::string> actuators;                     // static optimisation's: muscles, then reserves (none: off)
    std::vector<std::string> orientations;                  // orientation tasks (IMUs), in Field::Orientations order
    std::vector<std::string> reactions;                     // joint reactions, <joint>_on_<body>_in_<frame> (none: off)
    std::vector<std::string> contacts;                      // knee compartments, <joint>_medial and <joint>_lateral
    std::vector<std::string> feet;                          // feet with gait events ("right", "left"; none: off)
    std::vector<std::string> stamps;                        // FrameHeader::stamps

    int findCoordinate(const std::string& name) const;  // -1 if absent
    int findForce(const std::string& name) const;
    int findJoint(const std::string& name) const;
    int findActuator(const std::string& name) const;
    int findReaction(const std::string& name) const;
    int findContact(const std::string& name) const;
    int getNumPlates() const { return static_cast<int>(plateBodies.size()); }
    FrameCounts getCounts() const;
};

// The whole segment value: a PipelineInfo, its parents and its text, padded
// to 8 bytes. outputLayout is the output ring's; startedNs tells restarts apart.
std::vector<std::uint64_t> encodePipelineInfo(const Labels& labels, const FrameLayout& outputLayout, std::uint64_t startedNs);
// Throws std::runtime_error naming what is wrong (a truncated or foreign value).
Labels decodePipelineInfo(const PipelineInfo& info, std::size_t bytes);

}  // namespace rtmsk::pipeline
