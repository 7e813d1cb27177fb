#pragma once
// Inside the .osim loader (osim_loader.hpp is its interface): one reader per
// file, its work split by the file's own sections, one source file each:
//   osim_loader.cpp          the document, shared lookups, functions, frame paths
//   osim_bodies_joints.cpp   bodies, coordinates, joints, markers (both layouts)
//   osim_layout_4x.cpp       the 4.x layout: BodySet/JointSet, offset frames, IMUs
//   osim_layout_legacy.cpp   the older layouts: joints nested in bodies
//   osim_wrap_objects.cpp    wrap objects
//   osim_paths_muscles.cpp   path geometry, muscles, limit forces
//   osim_constraints.cpp     coordinate couplers
#include <tinyxml2.h>

#include <set>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "multibody/model.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk::osim {

using tinyxml2::XMLElement;

class OsimReader {
public:
    OsimReader(std::string file, LoadReport* report) : src_{std::move(file)}, report_(report) {}
    Model load(tinyxml2::XMLDocument& doc);

private:
    // ---- shared (osim_loader.cpp) ----
    static int findIn(const std::unordered_map<std::string, int>& index, const std::string& name) {
        const auto it = index.find(name);
        return it == index.end() ? -1 : it->second;
    }
    int findBody(const std::string& name) const { return findIn(bodyByName_, name); }
    int findCoordinate(const std::string& name) const { return findIn(coordinateByName_, name); }
    void addBody(Body body) {
        bodyByName_[body.name] = static_cast<int>(model_.bodies.size());
        model_.bodies.push_back(std::move(body));
    }
    void warnOnce(const std::string& kind, const std::string& why, const XMLElement* el);
    int requireBody(const std::string& bodyName, const XMLElement* where);
    // An empty set (<objects/>) says nothing worth a warning.
    static bool hasContent(const XMLElement* el) {
        const XMLElement* objs = el->FirstChildElement("objects");
        return objs ? objs->FirstChildElement() != nullptr : el->FirstChildElement() != nullptr;
    }
    static const XMLElement* objects(const XMLElement* set) { return set ? set->FirstChildElement("objects") : nullptr; }
    static Transform offset(const Eigen::Vector3d& translation, const Eigen::Vector3d& orientation) {
        return {rotationBodyFixedXYZ(orientation), translation};
    }
    ScalarFunction readFunction(const XMLElement* el);
    // The function of a TransformAxis: legacy files wrap it in <function>, 4.x
    // files name the function element itself "function".
    const XMLElement* findAxisFunction(const XMLElement* axisEl);
    // Offset frames are owned by a joint: "name" inside that joint, or
    // "/jointset/<joint>/<name>" from anywhere. Anything else names a body.
    std::pair<int, Transform> resolveFrame(const std::string& path, const std::string& owningJoint, const XMLElement* where);
    // The ForceSet's members rtmsk does not model, named once per type.
    void warnAboutUnmodelledForces(const XMLElement* forceSet);

    // ---- bodies, coordinates, joints, markers (osim_bodies_joints.cpp) ----
    Body readBody(const XMLElement* el, bool legacyInertia);
    // Released OpenSim models contain unphysical inertias (e.g. Rajagopal's
    // patellae). OpenSim replaces them, and so do we, identically, with a warning:
    // massless bodies get zero inertia; inertias that violate the triangle
    // inequality become spherical with the RMS of the given moments.
    void repairInertia(Body& b, const XMLElement* el);
    int readCoordinate(const XMLElement* el, int jointIndex);
    void readSpatialTransform(const XMLElement* st, Joint& joint, int jointIndex);
    // Non-custom joints expressed as the same six-axis transform.
    void buildStandardAxes(Joint& joint, const XMLElement* el);
    static JointType jointTypeOf(const std::string& tag);
    void checkJointTag(const XMLElement* el);
    // Coordinates, motion types and axes, shared by both file layouts.
    void readJointBody(const XMLElement* el, Joint& joint, const XMLElement* coordinateList);
    // OpenSim 4 derives a coordinate's motion type from the axes it drives:
    // rotational or translational when it drives an axis of that kind linearly,
    // coupled otherwise (such coordinates are written in their own units, never degrees).
    void classifyCustomMotionTypes(const Joint& joint);
    void addJoint(Joint joint);
    void addMarker(const XMLElement* m, int body, const Eigen::Vector3d& location);

    // ---- the 4.x layout (osim_layout_4x.cpp) ----
    void load4x(const XMLElement* modelEl);
    // Offset frames owned by bodies: "/bodyset/<body>/<frame>".
    void resolveBodyFrames();
    // Frames parented on other frames of the same joint, resolved in passes.
    void resolvePendingFrames();
    // OpenSense's IMU components (ComponentSet), each on a frame.
    void loadImus(const XMLElement* modelEl);

    // ---- the legacy layouts (osim_layout_legacy.cpp) ----
    void loadLegacy(const XMLElement* modelEl);

    // ---- wrap objects (osim_wrap_objects.cpp) ----
    // The bodies' WrapObjectSets. Shapes we do not compute (the Obst
    // classes) are remembered, and a path that wraps over one is left out.
    void loadWrapObjects();
    int findWrapObject(const std::string& name) const;

    // ---- path geometry, muscles, limit forces (osim_paths_muscles.cpp) ----
    // A body or frame reference: legacy <body>, 4.x <socket_parent_frame>.
    std::pair<int, Transform> readPointFrame(const XMLElement* p);
    // A coordinate reference: legacy <tag>, 4.x <socket_tag> holding a path.
    int readPointCoordinate(const XMLElement* p, const std::string& tag);
    void loadPaths(const XMLElement* forceSet);
    // Thelen2003Muscle's and Millard2012EquilibriumMuscle's parameters. Other
    // muscle classes are read with the parameters they share and Thelen's
    // curves; which class it was stays in Muscle::type, and static
    // optimisation refuses them by name.
    void readMuscle(const XMLElement* f, int path);
    // The curves as Millard2012EquilibriumMuscle shapes them for an
    // inextensible tendon (finalizeFromProperties' damped/rigid branch: the
    // active force-length floor and both end slopes of force-velocity go to
    // zero), and its minimum fibre length: the larger of the shortest active
    // length and the fixed-width pennation's length at maximum pennation.
    void readMillardCurves(const XMLElement* f, Muscle& m);
    void loadLimitForces(const XMLElement* forceSet);

    // ---- constraints (osim_constraints.cpp) ----
    void loadConstraints(const XMLElement* set);

    xml::Source src_;
    LoadReport* report_;
    Model model_;
    std::set<std::string> warned_;
    // Named offset frames (4.x): name -> (body, transform of the frame in that body).
    std::unordered_map<std::string, std::pair<int, Transform>> frames_;
    // Names to indices while loading: Model::find* searches linearly, which
    // made loading quadratic in the model's size.
    std::unordered_map<std::string, int> bodyByName_, coordinateByName_, markerByName_;
    std::vector<bool> motionTypeGiven_;  // per coordinate: the file states its motion type
    std::vector<std::pair<std::string, const XMLElement*>> pendingFrames_;  // ("joint/frame", its PhysicalOffsetFrame)
    std::vector<std::pair<std::string, const XMLElement*>> bodyFrames_;     // (body, its PhysicalOffsetFrame)
    std::vector<std::pair<std::string, const XMLElement*>> bodyWraps_;      // (body, one of its wrap objects)
    std::set<std::string> unsupportedWraps_;                                // wrap objects of shapes we do not compute
};

}  // namespace rtmsk::osim
