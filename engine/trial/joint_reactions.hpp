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
// default (child, ground), with OpenSim's warning. Without `warnings` (a
// pipeline file: a typo there must not go unseen) what OpenSim warns of and
// works around is refused instead.
#include <string>
#include <vector>

#include "algorithm/joint_reaction.hpp"

namespace rtmsk {

std::vector<JointReactionSpec> bindJointReactions(const Model& model, const std::vector<std::string>& jointNames,
                                                  std::vector<std::string> onBodies, std::vector<std::string> inFrames,
                                                  std::vector<std::string>* warnings);

// The tibiofemoral contact force split between the medial and lateral
// compartments, by frontal-plane moment balance (Winby et al. 2009): the
// knee's reaction on the tibia (its child), in the tibia's frame, at the
// knee's joint centre; its compressive component along the tibia's long
// axis (y, as OpenSim's models orient it) carried by two contact points
// half the intercondylar distance either side of the centre along the
// medial-lateral axis (z), so that the pair also carries the reaction's
// moment in the frontal plane (about the anterior axis, x):
//   medial + lateral = compressive force;
//   (d / 2) (lateral - medial) = frontal moment, signed so that a right
//   knee's lateral side is +z (a left knee's, -z).
// Which side a knee is on comes from the model: its centre's z in the root
// body's frame at the default pose (OpenSim's z points to the subject's
// right). The assumptions (a planar split, fixed contact points, the
// ligaments' share in the reaction) are in doc/analyze.md; no data here
// validates the compartments beyond these identities.
struct KneeContactSpec {
    int joint = -1;
    int tibia = -1;       // the joint's child body
    double lateralSign = 1;  // +1: lateral is the tibia's +z (a right knee), -1 (a left one)
    double halfWidth = 0.02;  // m
    std::string name;     // the joint's
};
struct KneeContact {
    double medial = 0, lateral = 0;  // N, compressive positive
    double compressive = 0;          // their sum: the reaction's compressive component
    double frontalMoment = 0;        // the reaction's moment about the tibia's anterior axis (N m)
};
// Joints by name; throws naming one the model lacks or one whose child has no
// distinct side (its centre on the mid-line).
std::vector<KneeContactSpec> bindKneeContacts(const Model& model, const std::vector<std::string>& joints, double intercondylarDistance);
// [rt] From the knee's load on the tibia in ground (calcJointReactions' joint loads) and the tibia's pose.
KneeContact calcKneeContact(const KneeContactSpec& spec, const JointLoad& loadInGround, const Transform& tibiaInGround);

}  // namespace rtmsk
