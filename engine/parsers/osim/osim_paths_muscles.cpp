// Path geometry (muscles, ligaments, path springs), muscles' parameters and
// coordinate limit forces, from the ForceSet.
#include <cmath>
#include <limits>
#include <stdexcept>
#include <tuple>

#include "multibody/geometry_path.hpp"
#include "parsers/osim/osim_reader.hpp"

namespace rtmsk::osim {

using xml::child;
using xml::childText;
using xml::errorAt;

// A body or frame reference: legacy <body>, 4.x <socket_parent_frame>.
std::pair<int, Transform> OsimReader::readPointFrame(const XMLElement* p) {
    if (const auto* b = child(p, "body")) return {requireBody(xml::text(b), b), Transform{}};
    const auto* f = child(p, "socket_parent_frame");
    if (!f) throw errorAt(src_, p, "path point '" + xml::name(p) + "' names no body (<body> or <socket_parent_frame>)");
    return resolveFrame(xml::text(f), "", f);
}

// A coordinate reference: legacy <tag>, 4.x <socket_tag> holding a path.
int OsimReader::readPointCoordinate(const XMLElement* p, const std::string& tag) {
    const std::string name = xml::childReference(p, tag);
    const int c = findCoordinate(name);
    const XMLElement* el = child(p, tag.c_str()) ? child(p, tag.c_str()) : child(p, ("socket_" + tag).c_str());
    if (c < 0) throw errorAt(src_, el ? el : p, "path point '" + xml::name(p) + "' names unknown coordinate '" + name + "' in <" + tag + ">");
    return c;
}

void OsimReader::loadPaths(const XMLElement* forceSet) {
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
void OsimReader::readMuscle(const XMLElement* f, int path) {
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
void OsimReader::readMillardCurves(const XMLElement* f, Muscle& m) {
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

void OsimReader::loadLimitForces(const XMLElement* forceSet) {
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

}  // namespace rtmsk::osim
