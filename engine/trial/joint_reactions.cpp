#include "trial/joint_reactions.hpp"

#include <algorithm>
#include <cctype>

#include "common/error.hpp"

namespace rtmsk {

namespace {

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s;
}

int findBody(const Model& model, const std::string& name) {
    for (std::size_t b = 0; b < model.bodies.size(); ++b)
        if (model.bodies[b].name == name) return static_cast<int>(b);
    return -1;
}

// The reporting frame of one entry: the body it is fixed on and where on it, and its name for the label.
void bindFrame(const Model& model, const Joint& joint, const std::string& frame, JointReactionSpec& spec) {
    const std::string keyword = lower(frame);
    if (keyword == "ground") {
        spec.frameBody = 0;
        spec.frameName = model.bodies[0].name;
        return;
    }
    if (keyword == "child" || keyword == "parent") {
        spec.frameBody = keyword == "child" ? joint.childBody : joint.parentBody;
        spec.frameName = model.bodies[static_cast<std::size_t>(spec.frameBody)].name;
        return;
    }
    if (const int b = findBody(model, frame); b >= 0) {
        spec.frameBody = b;
        spec.frameName = frame;
        return;
    }
    // A joint's own frame: "<joint>/<frame>", or the frame's name alone.
    const auto slash = frame.rfind('/');
    const std::string owner = slash == std::string::npos ? "" : frame.substr(0, slash), name = frame.substr(slash == std::string::npos ? 0 : slash + 1);
    for (const Joint& j : model.joints) {
        if (!owner.empty() && lower(owner) != lower(j.name) && owner.substr(owner.rfind('/') + 1) != j.name) continue;
        if (name == j.childFrameName) {
            spec.frameBody = j.childBody;
            spec.frameInBody = j.X_BM;
        } else if (name == j.parentFrameName) {
            spec.frameBody = j.parentBody;
            spec.frameInBody = j.X_PF;
        } else {
            continue;
        }
        spec.frameName = name;
        return;
    }
    throw Error("express_in_frame '" + frame + "' (joint " + joint.name + "): " + model.name +
                " has no such frame (ground, a body's name, child, parent, or a joint's frame such as '" + joint.name + "/" +
                joint.childFrameName + "')");
}

}  // namespace

std::vector<JointReactionSpec> bindJointReactions(const Model& model, const std::vector<std::string>& jointNames,
                                                  std::vector<std::string> onBodies, std::vector<std::string> inFrames,
                                                  std::vector<std::string>* warnings) {
    std::vector<std::string> names = jointNames;
    if (names.empty() || lower(names.front()) == "all") {
        names.clear();
        for (const Joint& j : model.joints) names.push_back(j.name);
    }
    if (onBodies.empty()) onBodies = {"child"};
    if (inFrames.empty()) inFrames = {"ground"};
    if (onBodies.size() != 1 && onBodies.size() != names.size()) {
        if (warnings) warnings->push_back("apply_on_bodies lists " + std::to_string(onBodies.size()) + " entries for " + std::to_string(names.size()) +
                                          " joints: every reaction is reported on the child body (as OpenSim does)");
        onBodies = {"child"};
    }
    if (inFrames.size() != 1 && inFrames.size() != names.size()) {
        if (warnings) warnings->push_back("express_in_frame lists " + std::to_string(inFrames.size()) + " entries for " + std::to_string(names.size()) +
                                          " joints: every reaction is expressed in ground (as OpenSim does)");
        inFrames = {"ground"};
    }
    std::vector<JointReactionSpec> specs;
    for (std::size_t i = 0; i < names.size(); ++i) {
        int joint = -1;
        for (std::size_t j = 0; j < model.joints.size() && joint < 0; ++j)
            if (model.joints[j].name == names[i]) joint = static_cast<int>(j);
        if (joint < 0) {
            if (warnings) warnings->push_back("joint_names: '" + names[i] + "' is not a joint of " + model.name + "; skipped (as OpenSim does)");
            continue;
        }
        const Joint& j = model.joints[static_cast<std::size_t>(joint)];
        JointReactionSpec spec;
        spec.joint = joint;
        const std::string on = lower(onBodies.size() == 1 ? onBodies[0] : onBodies[i]);
        if (on != "child" && on != "parent")
            throw Error("apply_on_bodies '" + (onBodies.size() == 1 ? onBodies[0] : onBodies[i]) + "' (joint " + j.name + "): child or parent");
        spec.onChild = on == "child";
        spec.appliedOnName = model.bodies[static_cast<std::size_t>(spec.onChild ? j.childBody : j.parentBody)].name;
        bindFrame(model, j, inFrames.size() == 1 ? inFrames[0] : inFrames[i], spec);
        specs.push_back(spec);
    }
    return specs;
}

}  // namespace rtmsk
