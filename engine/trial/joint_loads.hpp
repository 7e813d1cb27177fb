#pragma once
// The joint-load layout every output shares (rtmsk id's _joint_loads.sto,
// the pipeline's frames and joint_loads.sto), and its normalisation.
#include <string>
#include <vector>

#include "algorithm/inverse_dynamics.hpp"
#include "multibody/model.hpp"

namespace rtmsk {

// Joint loads labelled as OpenSim's JointReaction labels them: for each joint,
// what the parent applies to the child through it, about the joint centre,
// in the child's frame, then the parent's, then the centre in ground:
//   <joint>_on_<child>_in_<child>_{fx,fy,fz,mx,my,mz}
//   <joint>_on_<child>_in_<parent>_{fx,fy,fz,mx,my,mz}
//   <joint>_on_<child>_in_ground_{px,py,pz}
// The knee adduction moment is knee_<side>_on_tibia_<side>_in_tibia_<side>_mx
// in the gait models (the tibia's x points forwards).
inline constexpr int kJointLoadValues = 15;  // as the pipeline's Field::JointLoads
std::vector<std::string> getJointLoadLabels(const Model& model);
// [rt] One frame's values in that layout (kJointLoadValues per joint), into out.
void packJointLoads(const std::vector<JointLoad>& loads, double* out);
// Normalisation: "none", "mass" (forces and moments per kg of body mass) or
// "mass-height" (forces per kg, moments per kg and metre of height).
struct JointLoadScale {
    double force = 1, moment = 1;
    std::string description = "N, N m";
};
JointLoadScale makeJointLoadScale(const Model& model, const std::string& normalize, double heightM);
// Per column of the joint-load layout: the factor for that value (the centre is not scaled).
std::vector<double> getJointLoadColumnScales(const JointLoadScale& scale, std::size_t joints);

}  // namespace rtmsk
