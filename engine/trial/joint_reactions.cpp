#include "trial/joint_reactions.hpp"

#include <algorithm>
#include <cctype>

#include "common/error.hpp"
#include "multibody/kinematics.hpp"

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
    // What OpenSim warns of and works around: said in `warnings`, or without them refused.
    const auto doubt = [&](const std::string& problem, const std::string& workaround) {
        if (!warnings) throw Error(problem);
        warnings->push_back(problem + ": " + workaround + " (as OpenSim does)");
    };
    if (onBodies.size() != 1 && onBodies.size() != names.size()) {
        doubt("apply_on_bodies lists " + std::to_string(onBodies.size()) + " entries for " + std::to_string(names.size()) + " joints",
              "every reaction is reported on the child body");
        onBodies = {"child"};
    }
    if (inFrames.size() != 1 && inFrames.size() != names.size()) {
        doubt("express_in_frame lists " + std::to_string(inFrames.size()) + " entries for " + std::to_string(names.size()) + " joints",
              "every reaction is expressed in ground");
        inFrames = {"ground"};
    }
    std::vector<JointReactionSpec> specs;
    for (std::size_t i = 0; i < names.size(); ++i) {
        int joint = -1;
        for (std::size_t j = 0; j < model.joints.size() && joint < 0; ++j)
            if (model.joints[j].name == names[i]) joint = static_cast<int>(j);
        if (joint < 0) {
            doubt("joint_names: '" + names[i] + "' is not a joint of " + model.name, "skipped");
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

std::vector<KneeContactSpec> bindKneeContacts(const Model& model, const std::vector<std::string>& joints, double intercondylarDistance) {
    if (!(intercondylarDistance > 0)) throw Error("knee contact: the intercondylar distance must be positive");
    KinematicsData kin(model);
    calcPositionKinematics(model, kin, model.getDefaultQ(), false);
    std::vector<KneeContactSpec> out;
    for (const std::string& name : joints) {
        const auto it = std::find_if(model.joints.begin(), model.joints.end(), [&](const Joint& j) { return j.name == name; });
        if (it == model.joints.end()) throw Error("knee_contact: '" + name + "' is not a joint of " + model.name);
        KneeContactSpec spec;
        spec.joint = static_cast<int>(it - model.joints.begin());
        spec.tibia = it->childBody;
        spec.name = name;
        spec.halfWidth = intercondylarDistance / 2;
        // The side: the knee centre's z in the root's frame (the body ground's first joint moves).
        int root = spec.tibia;
        while (model.joints[static_cast<std::size_t>(model.bodies[static_cast<std::size_t>(root)].joint)].parentBody > 0)
            root = model.joints[static_cast<std::size_t>(model.bodies[static_cast<std::size_t>(root)].joint)].parentBody;
        const Eigen::Vector3d centre = kin.X_GB[static_cast<std::size_t>(spec.tibia)] * it->X_BM.p;
        const double z = (kin.X_GB[static_cast<std::size_t>(root)].inverse() * centre).z();
        if (std::abs(z) < 1e-3)
            throw Error("knee_contact: " + name + "'s centre lies on " + model.name + "'s mid-line, so which side is lateral is not known");
        spec.lateralSign = z > 0 ? 1 : -1;
        out.push_back(spec);
    }
    return out;
}

KneeContact calcKneeContact(const KneeContactSpec& spec, const JointLoad& load, const Transform& tibia) {
    // In the tibia's frame: x anterior, y along the shank (up), z medial-lateral.
    const Eigen::Vector3d force = tibia.R.transpose() * load.forceInGround, moment = tibia.R.transpose() * load.momentInGround;
    KneeContact c;
    c.compressive = -force.y();  // the femur pressing the tibia down its long axis
    c.frontalMoment = moment.x();
    // (d / 2)(s_l F_l + s_m F_m) = M_x with s_l = lateralSign, s_m = -lateralSign.
    const double difference = spec.lateralSign * c.frontalMoment / spec.halfWidth;  // F_l - F_m
    c.lateral = (c.compressive + difference) / 2;
    c.medial = (c.compressive - difference) / 2;
    return c;
}

}  // namespace rtmsk
