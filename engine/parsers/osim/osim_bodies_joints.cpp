// Bodies, coordinates, joints and markers, as both file layouts hold them.
#include <cmath>
#include <map>
#include <set>

#include "parsers/osim/osim_reader.hpp"

namespace rtmsk::osim {

using xml::child;
using xml::childText;
using xml::errorAt;

namespace {
const std::set<std::string> kKnownJointTypes = {"CustomJoint", "PinJoint",    "SliderJoint", "UniversalJoint",
                                                "GimbalJoint", "BallJoint",   "FreeJoint",   "PlanarJoint",
                                                "WeldJoint"};
}  // namespace

Body OsimReader::readBody(const XMLElement* el, bool legacyInertia) {
    Body b;
    b.name = xml::name(el);
    if (b.name.empty()) throw errorAt(src_, el, "<Body> without a name");
    b.mass = xml::childNumber(src_, el, "mass", 0.0);
    if (!(b.mass >= 0)) throw errorAt(src_, child(el, "mass"), "body '" + b.name + "' has a negative or NaN mass");
    b.massCenter = xml::childVec3(src_, el, "mass_center");
    if (const auto* in = child(el, "inertia")) {
        const auto v = xml::doubles(src_, in);
        if (v.size() != 6) throw errorAt(src_, in, "<inertia> of body '" + b.name + "' needs 6 numbers (xx yy zz xy xz yz)");
        b.inertia << v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2];
    } else if (legacyInertia || child(el, "inertia_xx")) {
        // Missing legacy moments default to 1, as OpenSim's upgrade of pre-30500 files does.
        const double xx = xml::childNumber(src_, el, "inertia_xx", 1), yy = xml::childNumber(src_, el, "inertia_yy", 1),
                     zz = xml::childNumber(src_, el, "inertia_zz", 1), xy = xml::childNumber(src_, el, "inertia_xy", 0),
                     xz = xml::childNumber(src_, el, "inertia_xz", 0), yz = xml::childNumber(src_, el, "inertia_yz", 0);
        b.inertia << xx, xy, xz, xy, yy, yz, xz, yz, zz;
    }
    repairInertia(b, el);
    for (const XMLElement* c = el->FirstChildElement(); c; c = c->NextSiblingElement()) {
        const std::string tag = c->Name();
        if (tag == "WrapObjectSet" && objects(c))
            for (const XMLElement* w = objects(c)->FirstChildElement(); w; w = w->NextSiblingElement()) bodyWraps_.push_back({b.name, w});
        if (tag == "attached_geometry" || tag == "VisibleObject")
            warnOnce("geometry", "display geometry is not used by kinematics", c);
        if (tag == "components")
            for (const XMLElement* f = c->FirstChildElement(); f; f = f->NextSiblingElement()) {
                // An offset frame on the body itself (an IMU's, as OpenSense places them).
                if (std::string(f->Name()) != "PhysicalOffsetFrame" || xml::lastPathComponent(childText(f, "socket_parent")) != "..")
                    throw errorAt(src_, f, "body '" + b.name + "' holds a <" + f->Name() + "> component (parent '" + childText(f, "socket_parent") +
                                               "'); only offset frames on the body itself are supported");
                bodyFrames_.push_back({b.name, f});
            }
    }
    return b;
}

// Released OpenSim models contain unphysical inertias (e.g. Rajagopal's
// patellae). OpenSim replaces them, and so do we, identically, with a warning:
// massless bodies get zero inertia; inertias that violate the triangle
// inequality become spherical with the RMS of the given moments.
void OsimReader::repairInertia(Body& b, const XMLElement* el) {
    const Eigen::Vector3d d = b.inertia.diagonal();
    if (b.mass <= 1e-14 && b.inertia.norm() > 1e-14) {
        warnOnce("inertia:" + b.name, "body '" + b.name + "' is massless but has inertia; inertia set to zero (as OpenSim does)", el);
        b.inertia.setZero();
        return;
    }
    const double slop = 1e-12 * std::max(1.0, d.cwiseAbs().maxCoeff());
    const bool valid = d.minCoeff() >= -slop && d[0] + d[1] + slop >= d[2] && d[0] + d[2] + slop >= d[1] && d[1] + d[2] + slop >= d[0];
    if (valid) return;
    const double spherical = d.norm() / std::sqrt(3.0);
    warnOnce("inertia:" + b.name, "body '" + b.name + "' has an invalid inertia (triangle inequality); reset to spherical " +
                                      std::to_string(spherical) + " kg m^2 (as OpenSim does)", el);
    b.inertia = spherical * Eigen::Matrix3d::Identity();
}

int OsimReader::readCoordinate(const XMLElement* el, int jointIndex) {
    Coordinate c;
    c.name = xml::name(el);
    if (c.name.empty()) throw errorAt(src_, el, "<Coordinate> without a name");
    if (findCoordinate(c.name) >= 0) throw errorAt(src_, el, "coordinate '" + c.name + "' is defined twice");
    c.joint = jointIndex;
    c.defaultValue = xml::childNumber(src_, el, "default_value", xml::childNumber(src_, el, "initial_value", 0.0));
    if (const auto* r = child(el, "range")) {
        const auto v = xml::doubles(src_, r, xml::NonFinite::InfinityAllowed);
        if (v.size() != 2) throw errorAt(src_, r, "<range> of coordinate '" + c.name + "' needs 2 numbers");
        c.rangeMin = v[0];
        c.rangeMax = v[1];
        if (c.rangeMin > c.rangeMax) throw errorAt(src_, r, "<range> of coordinate '" + c.name + "' has min > max");
    }
    c.clamped = xml::boolean(src_, child(el, "clamped"), false);
    c.locked = xml::boolean(src_, child(el, "locked"), false);
    if (xml::boolean(src_, child(el, "prescribed"), false))
        throw errorAt(src_, child(el, "prescribed"), "coordinate '" + c.name + "' is prescribed by a function of time, which is not supported");
    std::string mt = childText(el, "motion_type");
    for (auto& ch : mt) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    motionTypeGiven_.push_back(!mt.empty());
    if (mt == "rotational" || mt.empty()) c.motionType = MotionType::Rotational;
    else if (mt == "translational") c.motionType = MotionType::Translational;
    else if (mt == "coupled") c.motionType = MotionType::Coupled;
    else throw errorAt(src_, child(el, "motion_type"), "unknown motion_type '" + mt + "' of coordinate '" + c.name + "'");
    coordinateByName_[c.name] = static_cast<int>(model_.coordinates.size());
    model_.coordinates.push_back(c);
    return model_.getNumCoordinates() - 1;
}

void OsimReader::readSpatialTransform(const XMLElement* st, Joint& joint, int jointIndex) {
    static const char* kAxisNames[6] = {"rotation1", "rotation2", "rotation3", "translation1", "translation2", "translation3"};
    std::map<std::string, const XMLElement*> byName;
    for (const XMLElement* a = st->FirstChildElement("TransformAxis"); a; a = a->NextSiblingElement("TransformAxis"))
        byName[xml::name(a)] = a;
    for (int i = 0; i < 6; ++i) {
        TransformAxis axis;
        axis.isRotation = i < 3;
        axis.axis = i % 3 == 0 ? Eigen::Vector3d::UnitX() : i % 3 == 1 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
        const auto it = byName.find(kAxisNames[i]);
        if (it == byName.end()) {
            joint.axes.push_back(axis);
            continue;
        }
        const XMLElement* a = it->second;
        axis.axis = xml::childVec3(src_, a, "axis", axis.axis);
        if (axis.axis.norm() < 1e-12) throw errorAt(src_, a, "joint '" + joint.name + "': axis of " + kAxisNames[i] + " is zero");
        axis.axis.normalize();
        const std::string coords = childText(a, "coordinates");
        const auto* fnEl = findAxisFunction(a);
        if (!coords.empty()) {
            if (coords.find_first_of(" \t") != std::string::npos)
                throw errorAt(src_, a, "joint '" + joint.name + "': " + kAxisNames[i] +
                                           " depends on several coordinates, which is not supported");
            axis.coordinate = findCoordinate(coords);
            if (axis.coordinate < 0 || model_.coordinates[axis.coordinate].joint != jointIndex)
                throw errorAt(src_, a, "joint '" + joint.name + "': " + kAxisNames[i] + " names coordinate '" + coords +
                                           "', which is not one of this joint's coordinates");
            axis.function = fnEl ? readFunction(fnEl) : ScalarFunction::linear(1, 0);
        } else {
            axis.function = fnEl ? readFunction(fnEl) : ScalarFunction::constant(0);
            if (!axis.function.isConstant())
                throw errorAt(src_, a, "joint '" + joint.name + "': " + kAxisNames[i] + " has a non-constant function but no coordinate");
        }
        joint.axes.push_back(axis);
    }
}

// Non-custom joints expressed as the same six-axis transform.
void OsimReader::buildStandardAxes(Joint& joint, const XMLElement* el) {
    const auto& coords = joint.coordinates;
    auto need = [&](std::size_t n) {
        if (coords.size() != n)
            throw errorAt(src_, el, std::string(toString(joint.type)) + " '" + joint.name + "' needs " + std::to_string(n) +
                                        " coordinates, it has " + std::to_string(coords.size()));
    };
    auto add = [&](bool isRotation, const Eigen::Vector3d& axis, int c) {
        TransformAxis a;
        a.isRotation = isRotation;
        a.axis = axis;
        a.coordinate = c;
        a.function = ScalarFunction::linear(1, 0);
        joint.axes.push_back(a);
    };
    auto rot = [&](const Eigen::Vector3d& axis, int c) { add(true, axis, c); };
    auto trans = [&](const Eigen::Vector3d& axis, int c) { add(false, axis, c); };
    const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(), Z = Eigen::Vector3d::UnitZ();
    switch (joint.type) {
        case JointType::Pin: need(1); rot(Z, coords[0]); break;
        case JointType::Slider: need(1); trans(X, coords[0]); break;
        case JointType::Universal: need(2); rot(X, coords[0]); rot(Y, coords[1]); break;
        case JointType::Gimbal:
        case JointType::Ball: need(3); rot(X, coords[0]); rot(Y, coords[1]); rot(Z, coords[2]); break;
        case JointType::Free:
            need(6);
            rot(X, coords[0]); rot(Y, coords[1]); rot(Z, coords[2]);
            trans(X, coords[3]); trans(Y, coords[4]); trans(Z, coords[5]);
            break;
        case JointType::Planar: need(3); rot(Z, coords[0]); trans(X, coords[1]); trans(Y, coords[2]); break;
        case JointType::Weld: need(0); break;
        case JointType::Custom: break;
    }
    for (const auto& a : joint.axes) {
        auto& c = model_.coordinates[a.coordinate];
        if (!motionTypeGiven_[a.coordinate]) c.motionType = a.isRotation ? MotionType::Rotational : MotionType::Translational;
    }
}

JointType OsimReader::jointTypeOf(const std::string& tag) {
    if (tag == "CustomJoint") return JointType::Custom;
    if (tag == "PinJoint") return JointType::Pin;
    if (tag == "SliderJoint") return JointType::Slider;
    if (tag == "UniversalJoint") return JointType::Universal;
    if (tag == "GimbalJoint") return JointType::Gimbal;
    if (tag == "BallJoint") return JointType::Ball;
    if (tag == "FreeJoint") return JointType::Free;
    if (tag == "PlanarJoint") return JointType::Planar;
    return JointType::Weld;
}

void OsimReader::checkJointTag(const XMLElement* el) {
    const std::string tag = el->Name();
    if (!kKnownJointTypes.count(tag))
        throw errorAt(src_, el, "joint type <" + tag + "> ('" + xml::name(el) +
                                    "') is not supported (supported: CustomJoint, PinJoint, SliderJoint, UniversalJoint, "
                                    "GimbalJoint, BallJoint, FreeJoint, PlanarJoint, WeldJoint)");
    if (xml::boolean(src_, child(el, "reverse"), false))
        throw errorAt(src_, child(el, "reverse"), "joint '" + xml::name(el) + "' is reversed, which is not supported");
}

// Coordinates, motion types and axes, shared by both file layouts.
void OsimReader::readJointBody(const XMLElement* el, Joint& joint, const XMLElement* coordinateList) {
    const int jointIndex = static_cast<int>(model_.joints.size());
    if (coordinateList)
        for (const XMLElement* c = coordinateList->FirstChildElement("Coordinate"); c; c = c->NextSiblingElement("Coordinate"))
            joint.coordinates.push_back(readCoordinate(c, jointIndex));
    if (joint.type == JointType::Custom) {
        const auto* st = child(el, "SpatialTransform");
        if (!st) throw errorAt(src_, el, "CustomJoint '" + joint.name + "' has no <SpatialTransform>");
        readSpatialTransform(st, joint, jointIndex);
        classifyCustomMotionTypes(joint);
    } else {
        buildStandardAxes(joint, el);
    }
}

// OpenSim 4 derives a coordinate's motion type from the axes it drives:
// rotational or translational when it drives an axis of that kind linearly,
// coupled otherwise (such coordinates are written in their own units, never degrees).
void OsimReader::classifyCustomMotionTypes(const Joint& joint) {
    for (int c : joint.coordinates) {
        if (motionTypeGiven_[c]) continue;
        bool linearRotation = false, linearTranslation = false;
        for (const auto& a : joint.axes) {
            if (a.coordinate != c || !a.function.isLinearInArgument()) continue;
            (a.isRotation ? linearRotation : linearTranslation) = true;
        }
        model_.coordinates[c].motionType = linearRotation      ? MotionType::Rotational
                                           : linearTranslation ? MotionType::Translational
                                                               : MotionType::Coupled;
    }
}

void OsimReader::addJoint(Joint joint) {
    if (model_.bodies[joint.childBody].joint >= 0)
        throw makeError(src_.file, 0, "body '" + model_.bodies[joint.childBody].name + "' is the child of two joints");
    model_.bodies[joint.childBody].joint = static_cast<int>(model_.joints.size());
    model_.joints.push_back(std::move(joint));
}

void OsimReader::addMarker(const XMLElement* m, int body, const Eigen::Vector3d& location) {
    Marker marker;
    marker.name = xml::name(m);
    if (!markerByName_.emplace(marker.name, static_cast<int>(model_.markers.size())).second)
        throw errorAt(src_, m, "marker '" + marker.name + "' is defined twice");
    marker.body = body;
    marker.location = location;
    model_.markers.push_back(marker);
}

}  // namespace rtmsk::osim
