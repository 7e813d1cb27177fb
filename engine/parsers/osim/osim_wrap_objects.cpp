// Wrap objects: spheres, cylinders, ellipsoids and tori on bodies (and ground).
#include <cmath>

#include "parsers/osim/osim_reader.hpp"

namespace rtmsk::osim {

using xml::child;
using xml::childText;
using xml::errorAt;

// wrap objects of shapes we do not compute
// The bodies' WrapObjectSets. Shapes we do not compute (the Obst
// classes) are remembered, and a path that wraps over one is left out.
void OsimReader::loadWrapObjects() {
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

int OsimReader::findWrapObject(const std::string& name) const {
    for (std::size_t i = 0; i < model_.wrapObjects.size(); ++i)
        if (model_.wrapObjects[i].name == name) return static_cast<int>(i);
    return -1;
}

}  // namespace rtmsk::osim
