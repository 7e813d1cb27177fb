// Kinematic constraints: CoordinateCouplerConstraint (the patella couplers).
#include "parsers/osim/osim_reader.hpp"

namespace rtmsk::osim {

using xml::child;
using xml::childText;
using xml::errorAt;

void OsimReader::loadConstraints(const XMLElement* set) {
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

}  // namespace rtmsk::osim
