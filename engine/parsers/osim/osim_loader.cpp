#include "parsers/osim/osim_loader.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>
#include <set>
#include <tuple>

#include "common/error.hpp"
#include "multibody/geometry_path.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk {

using tinyxml2::XMLElement;
using xml::child;
using xml::childText;
using xml::errorAt;

namespace {

// Model children the loader knows: read (bodies, joints, ...), skipped silently
// (credits, units, ...) or skipped with a warning (kIgnoredWithWarning).
// Anything else is warned about as unknown.
const std::set<std::string> kKnownModelChildren = {
    "ForceSet", "ContactGeometrySet", "ControllerSet", "ProbeSet", "ModelVisualPreferences", "WrapObjectSet",
    "FrameGeometry", "attached_geometry", "VisibleObject", "credits", "publications", "length_units",
    "force_units", "defaults", "validateForces", "assembly_accuracy", "ComponentSet", "components",
    "MarkerSet_file", "gravity", "Ground", "BodySet", "JointSet", "ConstraintSet", "MarkerSet",
    "DynamicsEngine", "SimbodyEngine", "AnalysisSet", "ContactGeometries"};

const std::map<std::string, std::string> kIgnoredWithWarning = {
    {"ForceSet", "forces (muscles, actuators, springs) are read for their path geometry only"},
    {"ContactGeometrySet", "contact geometry is not used by kinematics"},
    {"ControllerSet", "controllers are not used by kinematics"},
    {"ProbeSet", "probes are not used by kinematics"},
    {"WrapObjectSet", "wrap objects only shape muscle paths"},
};

const std::set<std::string> kKnownJointTypes = {"CustomJoint", "PinJoint",    "SliderJoint", "UniversalJoint",
                                                "GimbalJoint", "BallJoint",   "FreeJoint",   "PlanarJoint",
                                                "WeldJoint"};


class Loader {
public:
    Loader(std::string file, LoadReport* report) : src_{std::move(file)}, report_(report) {}

    Model load(tinyxml2::XMLDocument& doc) {
        const XMLElement* root = &xml::getRoot(doc, src_.file);
        const XMLElement* modelEl = nullptr;
        if (std::string(root->Name()) == "OpenSimDocument") {
            model_.fileVersion = root->IntAttribute("Version", 0);
            modelEl = root->FirstChildElement("Model");
        } else if (std::string(root->Name()) == "Model") {
            modelEl = root;
        }
        if (!modelEl)
            throw errorAt(src_, root, "no <Model> element: this is not an OpenSim model file (root is <" +
                                          std::string(root->Name()) + ">)");
        model_.name = xml::name(modelEl);
        model_.sourceFile = src_.file;
        const std::string units = childText(modelEl, "length_units");
        if (!units.empty() && units != "meters" && units != "m")
            throw errorAt(src_, child(modelEl, "length_units"), "length units '" + units + "' are not supported; use meters");
        if (const auto* g = child(modelEl, "gravity")) model_.gravity = xml::vec3(src_, g);

        Body ground;
        ground.name = "ground";
        addBody(ground);

        // Very old files (10901) put the sets inside a <SimbodyEngine>.
        const XMLElement* sets = modelEl;
        if (const auto* engine = child(modelEl, "SimbodyEngine")) sets = engine;
        else if (const auto* engine2 = child(modelEl, "DynamicsEngine")) sets = engine2->FirstChildElement();

        for (const XMLElement* c = modelEl->FirstChildElement(); c; c = c->NextSiblingElement()) {
            const std::string tag = c->Name();
            if (kIgnoredWithWarning.count(tag)) {
                if (hasContent(c)) warnOnce(tag, kIgnoredWithWarning.at(tag), c);
            }
            else if (!kKnownModelChildren.count(tag))
                warnOnce(tag, "unknown model element, ignored", c);
        }

        if (child(sets, "JointSet")) load4x(sets);
        else loadLegacy(sets);

        loadConstraints(child(sets, "ConstraintSet"));
        loadImus(modelEl);
        if (const XMLElement* ground = child(modelEl, "Ground"); ground && objects(child(ground, "WrapObjectSet")))
            for (const XMLElement* w = objects(child(ground, "WrapObjectSet"))->FirstChildElement(); w; w = w->NextSiblingElement())
                bodyWraps_.push_back({"ground", w});
        loadWrapObjects();
        loadPaths(child(modelEl, "ForceSet"));
        loadLimitForces(child(modelEl, "ForceSet"));
        model_.finalize();
        return std::move(model_);
    }

private:
    xml::Source src_;
    LoadReport* report_;
    Model model_;
    std::set<std::string> warned_;
    // Named offset frames (4.x): name -> (body, transform of the frame in that body).
    std::unordered_map<std::string, std::pair<int, Transform>> frames_;
    // Names to indices while loading: Model::find* searches linearly, which
    // made loading quadratic in the model's size.
    std::unordered_map<std::string, int> bodyByName_, coordinateByName_, markerByName_;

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

    void warnOnce(const std::string& kind, const std::string& why, const XMLElement* el) {
        if (!warned_.insert(kind).second) return;
        const std::string msg = src_.file + ":" + std::to_string(el->GetLineNum()) + ": warning: <" + kind + "> " + why;
        if (report_) report_->warnings.push_back(msg);
    }

    int requireBody(const std::string& bodyName, const XMLElement* where) {
        const int b = findBody(bodyName);
        if (b < 0) throw errorAt(src_, where, "unknown body '" + bodyName + "'");
        return b;
    }

    // An empty set (<objects/>) says nothing worth a warning.
    static bool hasContent(const XMLElement* el) {
        const XMLElement* objs = el->FirstChildElement("objects");
        return objs ? objs->FirstChildElement() != nullptr : el->FirstChildElement() != nullptr;
    }

    static const XMLElement* objects(const XMLElement* set) {
        if (!set) return nullptr;
        const auto* objs = set->FirstChildElement("objects");
        return objs;
    }

    // ---- bodies ---------------------------------------------------------------
    Body readBody(const XMLElement* el, bool legacyInertia) {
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
    void repairInertia(Body& b, const XMLElement* el) {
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

    // ---- coordinates ------------------------------------------------------------
    int readCoordinate(const XMLElement* el, int jointIndex) {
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
    std::vector<bool> motionTypeGiven_;

    // ---- functions ----------------------------------------------------------------
    ScalarFunction readFunction(const XMLElement* el) {
        const std::string tag = el->Name();
        if (tag == "function" || tag == "coupled_coordinates_function") {
            const XMLElement* inner = el->FirstChildElement();
            if (!inner) throw errorAt(src_, el, "<" + tag + "> is empty");
            return readFunction(inner);
        }
        try {
            if (tag == "Constant") return ScalarFunction::constant(xml::childNumber(src_, el, "value", 0.0));
            if (tag == "LinearFunction") {
                const auto c = xml::doubles(src_, child(el, "coefficients"));
                if (c.size() != 2) throw errorAt(src_, el, "<LinearFunction> needs 2 coefficients (slope intercept)");
                return ScalarFunction::linear(c[0], c[1]);
            }
            if (tag == "PolynomialFunction") return ScalarFunction::polynomial(xml::doubles(src_, child(el, "coefficients")));
            if (tag == "SimmSpline" || tag == "NaturalCubicSpline")
                return ScalarFunction::cubicSpline(xml::doubles(src_, child(el, "x")), xml::doubles(src_, child(el, "y")));
            if (tag == "PiecewiseLinearFunction")
                return ScalarFunction::piecewiseLinear(xml::doubles(src_, child(el, "x")), xml::doubles(src_, child(el, "y")));
            if (tag == "MultiplierFunction") {
                const auto* f = child(el, "function");
                if (!f) throw errorAt(src_, el, "<MultiplierFunction> has no <function>");
                return readFunction(f).scaled(xml::childNumber(src_, el, "scale", 1.0));
            }
        } catch (const std::invalid_argument& e) {
            throw errorAt(src_, el, "<" + tag + ">: " + e.what());
        }
        throw errorAt(src_, el, "function type <" + tag + "> is not supported (supported: Constant, LinearFunction, "
                                "PolynomialFunction, SimmSpline, NaturalCubicSpline, PiecewiseLinearFunction, MultiplierFunction)");
    }

    // The function of a TransformAxis: legacy files wrap it in <function>, 4.x
    // files name the function element itself "function".
    const XMLElement* findAxisFunction(const XMLElement* axisEl) {
        if (const auto* f = child(axisEl, "function")) return f;
        for (const XMLElement* c = axisEl->FirstChildElement(); c; c = c->NextSiblingElement())
            if (xml::name(c) == "function") return c;
        return nullptr;
    }

    // ---- joints --------------------------------------------------------------------
    void readSpatialTransform(const XMLElement* st, Joint& joint, int jointIndex) {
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
    void buildStandardAxes(Joint& joint, const XMLElement* el) {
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

    static JointType jointTypeOf(const std::string& tag) {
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

    void checkJointTag(const XMLElement* el) {
        const std::string tag = el->Name();
        if (!kKnownJointTypes.count(tag))
            throw errorAt(src_, el, "joint type <" + tag + "> ('" + xml::name(el) +
                                        "') is not supported (supported: CustomJoint, PinJoint, SliderJoint, UniversalJoint, "
                                        "GimbalJoint, BallJoint, FreeJoint, PlanarJoint, WeldJoint)");
        if (xml::boolean(src_, child(el, "reverse"), false))
            throw errorAt(src_, child(el, "reverse"), "joint '" + xml::name(el) + "' is reversed, which is not supported");
    }

    // Coordinates, motion types and axes, shared by both file layouts.
    void readJointBody(const XMLElement* el, Joint& joint, const XMLElement* coordinateList) {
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
    void classifyCustomMotionTypes(const Joint& joint) {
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

    void addJoint(Joint joint) {
        if (model_.bodies[joint.childBody].joint >= 0)
            throw makeError(src_.file, 0, "body '" + model_.bodies[joint.childBody].name + "' is the child of two joints");
        model_.bodies[joint.childBody].joint = static_cast<int>(model_.joints.size());
        model_.joints.push_back(std::move(joint));
    }

    static Transform offset(const Eigen::Vector3d& translation, const Eigen::Vector3d& orientation) {
        return {rotationBodyFixedXYZ(orientation), translation};
    }

    // ---- 4.x layout ---------------------------------------------------------------
    // Offset frames are owned by a joint: "name" inside that joint, or
    // "/jointset/<joint>/<name>" from anywhere. Anything else names a body.
    std::pair<int, Transform> resolveFrame(const std::string& path, const std::string& owningJoint, const XMLElement* where) {
        const std::string leaf = xml::lastPathComponent(path);
        if (const auto it = frames_.find(owningJoint + "/" + path); it != frames_.end()) return it->second;
        const auto js = path.find("jointset/");
        if (js != std::string::npos)
            if (const auto it = frames_.find(path.substr(js + 9)); it != frames_.end()) return it->second;
        const auto bs = path.find("bodyset/");
        if (bs != std::string::npos)
            if (const auto it = frames_.find(path.substr(bs)); it != frames_.end()) return it->second;
        const int b = findBody(leaf);
        if (b < 0) throw errorAt(src_, where, "cannot resolve frame '" + path + "': no body or offset frame of that name");
        return {b, Transform{}};
    }

    void load4x(const XMLElement* modelEl) {
        if (const auto* bodies = objects(child(modelEl, "BodySet")))
            for (const XMLElement* b = bodies->FirstChildElement(); b; b = b->NextSiblingElement()) {
                if (std::string(b->Name()) != "Body")
                    throw errorAt(src_, b, "<" + std::string(b->Name()) + "> in BodySet is not supported");
                if (findBody(xml::name(b)) >= 0) throw errorAt(src_, b, "body '" + xml::name(b) + "' is defined twice");
                addBody(readBody(b, false));
            }
        resolveBodyFrames();
        const auto* joints = objects(child(modelEl, "JointSet"));
        // Offset frames first: a joint may name a frame declared by another joint.
        if (joints)
            for (const XMLElement* j = joints->FirstChildElement(); j; j = j->NextSiblingElement())
                if (const auto* fr = child(j, "frames"))
                    for (const XMLElement* f = fr->FirstChildElement(); f; f = f->NextSiblingElement()) {
                        if (std::string(f->Name()) != "PhysicalOffsetFrame")
                            throw errorAt(src_, f, "frame type <" + std::string(f->Name()) + "> is not supported");
                        pendingFrames_.push_back({xml::name(j) + "/" + xml::name(f), f});
                    }
        resolvePendingFrames();
        if (joints)
            for (const XMLElement* j = joints->FirstChildElement(); j; j = j->NextSiblingElement()) {
                checkJointTag(j);
                Joint joint;
                joint.name = xml::name(j);
                joint.type = jointTypeOf(j->Name());
                const auto [parentBody, X_PF] = resolveFrame(childText(j, "socket_parent_frame"), joint.name, child(j, "socket_parent_frame"));
                const auto [childBody, X_BM] = resolveFrame(childText(j, "socket_child_frame"), joint.name, child(j, "socket_child_frame"));
                if (childBody == 0) throw errorAt(src_, j, "joint '" + joint.name + "' has ground as its child");
                joint.parentBody = parentBody;
                joint.childBody = childBody;
                joint.X_PF = X_PF;
                joint.X_BM = X_BM;
                const XMLElement* coordList = child(j, "coordinates");
                if (!coordList) coordList = objects(child(j, "CoordinateSet"));
                readJointBody(j, joint, coordList);
                addJoint(std::move(joint));
            }
        if (const auto* markers = objects(child(modelEl, "MarkerSet")))
            for (const XMLElement* m = markers->FirstChildElement(); m; m = m->NextSiblingElement()) {
                if (std::string(m->Name()) != "Marker") throw errorAt(src_, m, "<" + std::string(m->Name()) + "> in MarkerSet is not supported");
                const auto [body, X_BF] = resolveFrame(childText(m, "socket_parent_frame"), "", m);
                addMarker(m, body, X_BF * xml::childVec3(src_, m, "location"));
            }
    }
    std::vector<std::pair<std::string, const XMLElement*>> pendingFrames_;
    std::vector<std::pair<std::string, const XMLElement*>> bodyFrames_;  // (body, its PhysicalOffsetFrame)
    std::vector<std::pair<std::string, const XMLElement*>> bodyWraps_;   // (body, one of its wrap objects)
    std::set<std::string> unsupportedWraps_;                              // wrap objects of shapes we do not compute

    // The bodies' WrapObjectSets. Shapes we do not compute (the Obst
    // classes) are remembered, and a path that wraps over one is left out.
    void loadWrapObjects() {
        for (const auto& wrap : bodyWraps_) {
            const XMLElement* el = wrap.second;  // not a structured binding: the lambda below captures it
            const std::string& bodyName = wrap.first;
            const std::string tag = el->Name(), name = xml::name(el);
            WrapObject w;
            w.name = name;
            if (tag == "WrapSphere") w.shape = WrapObject::Shape::Sphere;
            else if (tag == "WrapCylinder") w.shape = WrapObject::Shape::Cylinder;
            else if (tag == "WrapEllipsoid") w.shape = WrapObject::Shape::Ellipsoid;
            else if (tag == "WrapTorus") w.shape = WrapObject::Shape::Torus;
            else {
                warnOnce("wrap:" + tag, "wrap object shape not supported; the paths wrapping over one are left out", el);
                unsupportedWraps_.insert(name);
                continue;
            }
            if (findWrapObject(name) >= 0) throw errorAt(src_, el, "a second wrap object named '" + name + "'");
            w.body = findBody(bodyName);
            w.X_BW = offset(xml::childVec3(src_, el, "translation"), xml::childVec3(src_, el, "xyz_body_rotation"));
            w.active = xml::boolean(src_, child(el, "active"), true);
            const std::string quadrant = childText(el, "quadrant");
            if (quadrant.empty() || quadrant == "all" || quadrant == "ALL" || quadrant == "All" || quadrant == "Unassigned") {
                w.wrapSign = 0;
            } else {
                std::string q = quadrant;
                int sign = 1;
                if (q[0] == '-' || q[0] == '+') {
                    sign = q[0] == '-' ? -1 : 1;
                    q = q.substr(1);
                }
                if (q != "x" && q != "X" && q != "y" && q != "Y" && q != "z" && q != "Z")
                    throw errorAt(src_, child(el, "quadrant"), "wrap object '" + name + "': quadrant '" + quadrant + "' is not one of x, -x, y, -y, z, -z, all");
                w.wrapAxis = (q == "x" || q == "X") ? 0 : (q == "y" || q == "Y") ? 1 : 2;
                w.wrapSign = sign;
            }
            auto positive = [&](const char* what, double v) {
                if (!(v > 0) || !std::isfinite(v))
                    throw errorAt(src_, el, "wrap object '" + name + "': its " + what + " must be a positive number");
                return v;
            };
            if (w.shape == WrapObject::Shape::Ellipsoid) {
                w.radii = xml::childVec3(src_, el, "dimensions");
                for (int k = 0; k < 3; ++k) positive("dimensions", w.radii[k]);
            } else if (w.shape == WrapObject::Shape::Torus) {
                w.radius = positive("inner_radius", xml::childNumber(src_, el, "inner_radius", -1.0));
                w.outerRadius = positive("outer_radius", xml::childNumber(src_, el, "outer_radius", -1.0));
                if (w.outerRadius <= w.radius)
                    throw errorAt(src_, el, "wrap torus '" + name + "': its outer_radius must exceed its inner_radius");
            } else {
                w.radius = positive("radius", xml::childNumber(src_, el, "radius", 1.0));
                if (w.shape == WrapObject::Shape::Cylinder) w.length = positive("length", xml::childNumber(src_, el, "length", 1.0));
            }
            model_.wrapObjects.push_back(w);
        }
    }

    int findWrapObject(const std::string& name) const {
        for (std::size_t i = 0; i < model_.wrapObjects.size(); ++i)
            if (model_.wrapObjects[i].name == name) return static_cast<int>(i);
        return -1;
    }

    // Offset frames owned by bodies: "/bodyset/<body>/<frame>".
    void resolveBodyFrames() {
        for (const auto& [bodyName, f] : bodyFrames_)
            frames_["bodyset/" + bodyName + "/" + xml::name(f)] = {findBody(bodyName),
                                                                  offset(xml::childVec3(src_, f, "translation"), xml::childVec3(src_, f, "orientation"))};
    }

    // OpenSense's IMU components (ComponentSet), each on a frame.
    void loadImus(const XMLElement* modelEl) {
        const auto* objs = objects(child(modelEl, "ComponentSet"));
        for (const XMLElement* c = objs ? objs->FirstChildElement() : nullptr; c; c = c->NextSiblingElement()) {
            if (std::string(c->Name()) != "IMU") {
                warnOnce("component:" + std::string(c->Name()), "component is not used by rtmsk, ignored", c);
                continue;
            }
            Imu imu;
            imu.name = xml::name(c);
            const std::string frame = childText(c, "socket_frame");
            if (frame.empty()) throw errorAt(src_, c, "IMU '" + imu.name + "' names no <socket_frame>");
            std::tie(imu.body, imu.X_BS) = resolveFrame(frame, "", child(c, "socket_frame"));
            model_.imus.push_back(imu);
        }
    }

    void resolvePendingFrames() {
        // Frames may be parented on other frames of the same joint; resolve in
        // passes until nothing changes (each pass is linear in the frames left).
        std::unordered_set<std::string> pendingNames;
        for (const auto& p : pendingFrames_) pendingNames.insert(p.first);
        while (!pendingFrames_.empty()) {
            std::vector<std::pair<std::string, const XMLElement*>> unresolved;
            for (const auto& [name, f] : pendingFrames_) {
                const std::string jointName = name.substr(0, name.find('/'));
                const std::string parent = childText(f, "socket_parent");
                const std::string leaf = xml::lastPathComponent(parent);
                const std::string sibling = jointName + "/" + leaf;
                const bool parentIsFrame = frames_.count(sibling) > 0 && parent.find("bodyset") == std::string::npos;
                const int body = findBody(leaf);
                if (!parentIsFrame && body < 0) {
                    if (!pendingNames.count(sibling))
                        throw errorAt(src_, f, "offset frame '" + name + "' is attached to '" + parent + "', which does not exist");
                    unresolved.emplace_back(name, f);
                    continue;
                }
                const auto base = parentIsFrame ? frames_.at(sibling) : std::pair<int, Transform>{body, Transform{}};
                const Transform X = offset(xml::childVec3(src_, f, "translation"), xml::childVec3(src_, f, "orientation"));
                frames_[name] = {base.first, base.second * X};
                pendingNames.erase(name);
            }
            if (unresolved.size() == pendingFrames_.size()) throw errorAt(src_, unresolved.front().second, "offset frames form a cycle");
            pendingFrames_.swap(unresolved);
        }
    }

    void addMarker(const XMLElement* m, int body, const Eigen::Vector3d& location) {
        Marker marker;
        marker.name = xml::name(m);
        if (!markerByName_.emplace(marker.name, static_cast<int>(model_.markers.size())).second)
            throw errorAt(src_, m, "marker '" + marker.name + "' is defined twice");
        marker.body = body;
        marker.location = location;
        model_.markers.push_back(marker);
    }

    // ---- legacy layout (joints nested in bodies) -----------------------------------
    void loadLegacy(const XMLElement* modelEl) {
        const auto* bodies = objects(child(modelEl, "BodySet"));
        if (!bodies) throw errorAt(src_, modelEl, "model has neither a <JointSet> nor a <BodySet>");
        // Pass 1: bodies, so that joints can refer to parents listed later.
        for (const XMLElement* b = bodies->FirstChildElement(); b; b = b->NextSiblingElement()) {
            if (std::string(b->Name()) != "Body") throw errorAt(src_, b, "<" + std::string(b->Name()) + "> in BodySet is not supported");
            const std::string bn = xml::name(b);
            if (bn == "ground") {
                model_.bodies[0].name = "ground";
                bodyByName_["ground"] = 0;
                if (const auto* wraps = objects(child(b, "WrapObjectSet")))
                    for (const XMLElement* w = wraps->FirstChildElement(); w; w = w->NextSiblingElement()) bodyWraps_.push_back({"ground", w});
                continue;
            }
            if (findBody(bn) >= 0) throw errorAt(src_, b, "body '" + bn + "' is defined twice");
            addBody(readBody(b, true));
        }
        // Pass 2: the joint inside each body.
        for (const XMLElement* b = bodies->FirstChildElement(); b; b = b->NextSiblingElement()) {
            const std::string bn = xml::name(b);
            const XMLElement* wrapper = child(b, "Joint");
            const XMLElement* j = wrapper ? wrapper->FirstChildElement() : nullptr;
            if (bn == "ground") continue;
            if (!j) throw errorAt(src_, b, "body '" + bn + "' has no joint");
            checkJointTag(j);
            Joint joint;
            joint.name = xml::name(j);
            joint.type = jointTypeOf(j->Name());
            joint.childBody = findBody(bn);
            joint.parentBody = requireBody(childText(j, "parent_body"), child(j, "parent_body") ? child(j, "parent_body") : j);
            joint.X_PF = offset(xml::childVec3(src_, j, "location_in_parent"), xml::childVec3(src_, j, "orientation_in_parent"));
            joint.X_BM = offset(xml::childVec3(src_, j, "location"), xml::childVec3(src_, j, "orientation"));
            readJointBody(j, joint, objects(child(j, "CoordinateSet")));
            addJoint(std::move(joint));
        }
        if (const auto* markers = objects(child(modelEl, "MarkerSet")))
            for (const XMLElement* m = markers->FirstChildElement(); m; m = m->NextSiblingElement()) {
                if (std::string(m->Name()) != "Marker") throw errorAt(src_, m, "<" + std::string(m->Name()) + "> in MarkerSet is not supported");
                const auto* bodyEl = child(m, "body");
                addMarker(m, requireBody(xml::text(bodyEl), bodyEl ? bodyEl : m), xml::childVec3(src_, m, "location"));
            }
    }

    // ---- path geometry (muscles, ligaments, path springs) ---------------------------
    // A body or frame reference: legacy <body>, 4.x <socket_parent_frame>.
    std::pair<int, Transform> readPointFrame(const XMLElement* p) {
        if (const auto* b = child(p, "body")) return {requireBody(xml::text(b), b), Transform{}};
        const auto* f = child(p, "socket_parent_frame");
        if (!f) throw errorAt(src_, p, "path point '" + xml::name(p) + "' names no body (<body> or <socket_parent_frame>)");
        return resolveFrame(xml::text(f), "", f);
    }

    // A coordinate reference: legacy <tag>, 4.x <socket_tag> holding a path.
    int readPointCoordinate(const XMLElement* p, const std::string& tag) {
        const std::string name = xml::childReference(p, tag);
        const int c = findCoordinate(name);
        const XMLElement* el = child(p, tag.c_str()) ? child(p, tag.c_str()) : child(p, ("socket_" + tag).c_str());
        if (c < 0) throw errorAt(src_, el ? el : p, "path point '" + xml::name(p) + "' names unknown coordinate '" + name + "' in <" + tag + ">");
        return c;
    }

    void loadPaths(const XMLElement* forceSet) {
        const auto* objs = objects(forceSet);
        if (!objs) return;
        for (const XMLElement* f = objs->FirstChildElement(); f; f = f->NextSiblingElement()) {
            const XMLElement* gp = child(f, "GeometryPath");
            if (!gp) continue;
            GeometryPath path;
            path.force = xml::name(f);
            path.forceType = f->Name();
            const auto* points = objects(child(gp, "PathPointSet"));
            bool supported = true;
            for (const XMLElement* p = points ? points->FirstChildElement() : nullptr; p; p = p->NextSiblingElement()) {
                const std::string tag = p->Name();
                PathPoint point;
                point.name = xml::name(p);
                std::tie(point.body, point.X_BF) = readPointFrame(p);
                if (tag == "PathPoint") {
                    point.location = xml::childVec3(src_, p, "location");
                } else if (tag == "ConditionalPathPoint") {
                    point.kind = PathPoint::Kind::Conditional;
                    point.location = xml::childVec3(src_, p, "location");
                    point.rangeCoordinate = readPointCoordinate(p, "coordinate");
                    const auto r = xml::doubles(src_, child(p, "range"));
                    if (r.size() != 2) throw errorAt(src_, p, "conditional path point '" + point.name + "' needs a <range> of 2 numbers");
                    point.rangeMin = r[0];
                    point.rangeMax = r[1];
                } else if (tag == "MovingPathPoint") {
                    point.kind = PathPoint::Kind::Moving;
                    static const char* kAxes[3] = {"x", "y", "z"};
                    for (int k = 0; k < 3; ++k) {
                        const auto* fn = child(p, (std::string(kAxes[k]) + "_location").c_str());
                        if (!fn || !fn->FirstChildElement()) continue;  // OpenSim: an absent function is 0
                        point.locationFunction[k] = readFunction(fn->FirstChildElement());
                        point.locationCoordinate[k] = readPointCoordinate(p, std::string(kAxes[k]) + "_coordinate");
                    }
                } else {
                    warnOnce("pathpoint:" + tag, "path point type not supported; the paths holding one are left out", p);
                    supported = false;
                    break;
                }
                path.points.push_back(std::move(point));
            }
            if (const auto* wraps = supported ? objects(child(gp, "PathWrapSet")) : nullptr)
                for (const XMLElement* w = wraps->FirstChildElement(); w; w = w->NextSiblingElement()) {
                    const std::string objectName = childText(w, "wrap_object");
                    if (unsupportedWraps_.count(objectName)) {
                        supported = false;
                        break;
                    }
                    PathWrap pw;
                    pw.wrapObject = findWrapObject(objectName);
                    if (pw.wrapObject < 0)
                        throw errorAt(src_, w, "path of '" + path.force + "' wraps over '" + objectName + "', which no body's WrapObjectSet holds");
                    const std::string method = childText(w, "method");
                    if (method.empty() || method == "hybrid" || method == "Hybrid") pw.method = PathWrap::Method::Hybrid;
                    else if (method == "midpoint" || method == "Midpoint") pw.method = PathWrap::Method::Midpoint;
                    else if (method == "axial" || method == "Axial") pw.method = PathWrap::Method::Axial;
                    else throw errorAt(src_, child(w, "method"), "path of '" + path.force + "': wrap method '" + method + "' is not hybrid, midpoint or axial");
                    if (const XMLElement* range = child(w, "range")) {
                        const auto r = xml::doubles(src_, range);
                        if (r.size() != 2) throw errorAt(src_, range, "path of '" + path.force + "': a PathWrap's <range> needs 2 numbers");
                        // 1-based point numbers, or below 1 for the first / the last point.
                        const double n = static_cast<double>(path.points.size());
                        for (double v : r)
                            if (!(v == std::floor(v) && v <= n && v >= -n))
                                throw errorAt(src_, range, "path of '" + path.force + "': PathWrap <range> " + xml::text(range) +
                                                               " is not two point numbers of its " + std::to_string(path.points.size()) + " points");
                        pw.startPoint = static_cast<int>(r[0]);
                        pw.endPoint = static_cast<int>(r[1]);
                    }
                    path.wraps.push_back(pw);
                }
            if (!supported) continue;
            if (static_cast<int>(path.points.size() + 2 * path.wraps.size()) > kMaxPathStops)
                throw errorAt(src_, gp, "path of '" + path.force + "' has " + std::to_string(path.points.size()) + " points and " +
                                            std::to_string(path.wraps.size()) + " wraps; at most " + std::to_string(kMaxPathStops) +
                                            " points once wrapped are supported");
            model_.paths.push_back(std::move(path));
            if (model_.paths.back().forceType.find("Muscle") != std::string::npos) readMuscle(f, static_cast<int>(model_.paths.size()) - 1);
        }
    }

    // Thelen2003Muscle's and Millard2012EquilibriumMuscle's parameters. Other
    // muscle classes are read with the parameters they share and Thelen's
    // curves; which class it was stays in Muscle::type, and static
    // optimisation refuses them by name.
    void readMuscle(const XMLElement* f, int path) {
        if (!xml::boolean(src_, child(f, "appliesForce"), true) || xml::boolean(src_, child(f, "isDisabled"), false)) return;
        Muscle m;
        m.name = xml::name(f);
        m.type = f->Name();
        m.path = path;
        auto positive = [&](const char* tag, double fallback) {
            const double v = xml::childNumber(src_, f, tag, fallback);
            if (!(v > 0)) throw errorAt(src_, child(f, tag) ? child(f, tag) : f, "muscle '" + m.name + "': <" + tag + "> must be positive");
            return v;
        };
        // Absent: OpenSim's Muscle defaults.
        m.maxIsometricForce = positive("max_isometric_force", 1000);
        m.optimalFiberLength = positive("optimal_fiber_length", 0.1);
        m.tendonSlackLength = positive("tendon_slack_length", 0.2);
        m.pennationAngleAtOptimal = xml::childNumber(src_, f, "pennation_angle_at_optimal", xml::childNumber(src_, f, "pennation_angle", 0.0));
        m.maximumPennationAngle = xml::childNumber(src_, f, "maximum_pennation_angle", m.maximumPennationAngle);
        m.maxContractionVelocity = positive("max_contraction_velocity", 10);
        m.kShapeActive = positive("KshapeActive", 0.45);
        m.af = positive("Af", 0.25);
        m.flen = xml::childNumber(src_, f, "Flen", 1.4);
        if (!(m.flen > 1)) throw errorAt(src_, child(f, "Flen"), "muscle '" + m.name + "': <Flen> must be greater than 1");
        m.fvExtrapolationThreshold = xml::childNumber(src_, f, "fv_linear_extrap_threshold", 0.95);
        const double minimumActivation = xml::childNumber(src_, f, "minimum_activation", 0.01);
        m.minControl = xml::childNumber(src_, f, "min_control", minimumActivation);
        m.maxControl = xml::childNumber(src_, f, "max_control", 1.0);
        if (m.minControl > m.maxControl) throw errorAt(src_, f, "muscle '" + m.name + "': min_control exceeds max_control");
        if (m.type == "Millard2012EquilibriumMuscle") readMillardCurves(f, m);
        model_.muscles.push_back(m);
    }

    // The curves as Millard2012EquilibriumMuscle shapes them for an
    // inextensible tendon (finalizeFromProperties' damped/rigid branch: the
    // active force-length floor and both end slopes of force-velocity go to
    // zero), and its minimum fibre length: the larger of the shortest active
    // length and the fixed-width pennation's length at maximum pennation.
    void readMillardCurves(const XMLElement* f, Muscle& m) {
        m.curves = Muscle::Curves::Millard2012;
        const XMLElement* fl = child(f, "ActiveForceLengthCurve");
        const XMLElement* fv = child(f, "ForceVelocityCurve");
        auto number = [&](const XMLElement* curve, const char* tag, double fallback) {
            return curve ? xml::childNumber(src_, curve, tag, fallback) : fallback;
        };
        const double minActive = number(fl, "min_norm_active_fiber_length", 0.47 - 0.0259);
        try {
            m.activeForceLength = makeActiveForceLengthCurve(minActive, number(fl, "transition_norm_fiber_length", 0.73),
                                                             number(fl, "max_norm_active_fiber_length", 1.8123),
                                                             number(fl, "shallow_ascending_slope", 0.8616), 0.0);
            m.forceVelocity = makeForceVelocityCurve(
                std::min(0.0, number(fv, "concentric_slope_at_vmax", 0.0)), number(fv, "concentric_slope_near_vmax", 0.25),
                number(fv, "isometric_slope", 5.0), std::min(0.0, number(fv, "eccentric_slope_at_vmax", 0.0)),
                number(fv, "eccentric_slope_near_vmax", 0.15), number(fv, "max_eccentric_velocity_force_multiplier", 1.4),
                number(fv, "concentric_curviness", 0.6), number(fv, "eccentric_curviness", 0.9));
        } catch (const std::invalid_argument& e) {
            throw errorAt(src_, f, "muscle '" + m.name + "': " + e.what());
        }
        const double height = m.optimalFiberLength * std::sin(m.pennationAngleAtOptimal);
        const double pennated = m.maximumPennationAngle > 1e-14 ? height / std::sin(m.maximumPennationAngle) : 0.01 * m.optimalFiberLength;
        m.minimumFiberLength = std::max(1.8e-14, std::max(minActive * m.optimalFiberLength, pennated));
    }

    void loadLimitForces(const XMLElement* forceSet) {
        const auto* objs = objects(forceSet);
        for (const XMLElement* f = objs ? objs->FirstChildElement() : nullptr; f; f = f->NextSiblingElement()) {
            if (std::string(f->Name()) != "CoordinateLimitForce") continue;
            if (!xml::boolean(src_, child(f, "appliesForce"), true) || xml::boolean(src_, child(f, "isDisabled"), false)) continue;
            CoordinateLimitForce c;
            c.name = xml::name(f);
            const std::string coordinate = childText(f, "coordinate");
            c.coordinate = findCoordinate(coordinate);
            if (c.coordinate < 0) throw errorAt(src_, child(f, "coordinate") ? child(f, "coordinate") : f,
                                                "CoordinateLimitForce '" + c.name + "' names unknown coordinate '" + coordinate + "'");
            // The file's angles are degrees (stiffness per degree) for a rotational coordinate.
            const double w = model_.coordinates[static_cast<std::size_t>(c.coordinate)].motionType == MotionType::Rotational ? M_PI / 180 : 1.0;
            auto number = [&](const char* tag) {
                const double v = xml::childNumber(src_, f, tag, std::numeric_limits<double>::quiet_NaN());
                if (!std::isfinite(v)) throw errorAt(src_, child(f, tag) ? child(f, tag) : f, "CoordinateLimitForce '" + c.name + "' needs a finite <" + tag + ">");
                return v;
            };
            c.upperStiffness = number("upper_stiffness") / w;
            c.upperLimit = number("upper_limit") * w;
            c.lowerStiffness = number("lower_stiffness") / w;
            c.lowerLimit = number("lower_limit") * w;
            c.damping = number("damping") / w;
            c.transition = number("transition") * w;
            if (!(c.transition > 0) || !(c.upperStiffness > 0) || !(c.lowerStiffness > 0))
                throw errorAt(src_, f, "CoordinateLimitForce '" + c.name + "': stiffnesses and transition must be positive");
            model_.limitForces.push_back(c);
        }
    }

    // ---- constraints ---------------------------------------------------------------
    void loadConstraints(const XMLElement* set) {
        const auto* objs = objects(set);
        if (!objs) return;
        for (const XMLElement* c = objs->FirstChildElement(); c; c = c->NextSiblingElement()) {
            const std::string tag = c->Name();
            if (tag != "CoordinateCouplerConstraint")
                throw errorAt(src_, c, "constraint type <" + tag + "> ('" + xml::name(c) +
                                           "') is not supported; only CoordinateCouplerConstraint is");
            const bool enforced = child(c, "isEnforced") ? xml::boolean(src_, child(c, "isEnforced"), true)
                                                         : !xml::boolean(src_, child(c, "isDisabled"), false);
            if (!enforced) {
                warnOnce("disabled-constraint:" + xml::name(c), "constraint is disabled in the file and is ignored", c);
                continue;
            }
            CoordinateCoupler cc;
            cc.name = xml::name(c);
            const std::string indep = childText(c, "independent_coordinate_names");
            if (indep.find_first_of(" \t") != std::string::npos)
                throw errorAt(src_, c, "coupler '" + cc.name + "' has several independent coordinates, which is not supported");
            cc.independent = findCoordinate(indep);
            cc.dependent = findCoordinate(childText(c, "dependent_coordinate_name"));
            if (cc.independent < 0) throw errorAt(src_, c, "coupler '" + cc.name + "' names unknown independent coordinate '" + indep + "'");
            if (cc.dependent < 0)
                throw errorAt(src_, c, "coupler '" + cc.name + "' names unknown dependent coordinate '" +
                                           childText(c, "dependent_coordinate_name") + "'");
            const auto* fn = child(c, "coupled_coordinates_function");
            if (!fn) throw errorAt(src_, c, "coupler '" + cc.name + "' has no <coupled_coordinates_function>");
            cc.function = readFunction(fn).scaled(xml::childNumber(src_, c, "scale_factor", 1.0));
            for (const auto& other : model_.couplers)
                if (other.dependent == cc.dependent)
                    throw errorAt(src_, c, "coordinate '" + model_.coordinates[cc.dependent].name + "' is the dependent of two couplers");
            model_.couplers.push_back(cc);
        }
    }
};

}  // namespace

Model loadOsimModel(const std::string& path, LoadReport* report) {
    tinyxml2::XMLDocument doc;
    xml::loadDocument(doc, path);
    return Loader(path, report).load(doc);
}

Model loadOsimModelFromString(const std::string& xmlText, const std::string& nameForMessages, LoadReport* report) {
    tinyxml2::XMLDocument doc;
    if (const auto rc = doc.Parse(xmlText.c_str()); rc != tinyxml2::XML_SUCCESS && rc != tinyxml2::XML_ERROR_EMPTY_DOCUMENT)
        throw makeError(nameForMessages, doc.ErrorLineNum(), std::string("malformed XML: ") + doc.ErrorStr());
    return Loader(nameForMessages, report).load(doc);
}

}  // namespace rtmsk
