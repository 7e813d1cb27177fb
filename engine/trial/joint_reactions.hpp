#pragma once
// OpenSim's JointReaction lists bound to a model, for the batch tool
// (rtmsk analyze --setup) and the live stage alike:
//   joint_names      joints by name, or ALL (any case): every joint, in the
//                    JointSet's order. A name the model lacks is skipped with
//                    a warning, as OpenSim skips it.
//   apply_on_bodies  child or parent, per joint (one entry: for all).
//   express_in_frame ground, a body's name, child or parent (that joint's
//                    child or parent body), or a joint's own frame by its
//                    path ("pin1/rod1_offset") or name, per joint (one entry:
//                    for all). A frame the model lacks is an error naming it.
// A list whose length is neither 1 nor joint_names' falls back to OpenSim's
// default (child, ground), with OpenSim's warning.
#include <string>
#include <vector>

#include "algorithm/joint_reaction.hpp"

namespace rtmsk {

std::vector<JointReactionSpec> bindJointReactions(const Model& model, const std::vector<std::string>& jointNames,
                                                  std::vector<std::string> onBodies, std::vector<std::string> inFrames,
                                                  std::vector<std::string>* warnings);

}  // namespace rtmsk
