#include "parsers/setup/external_loads_setup.hpp"

#include <filesystem>
#include <fstream>

#include "common/error.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk {

using tinyxml2::XMLElement;

ExternalLoadsSpec readExternalLoads(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* el = &xml::loadToolElement(doc, path, "ExternalLoads", "an ExternalLoads file");
    ExternalLoadsSpec spec;
    spec.file = path;
    const std::string data = xml::childText(el, "datafile");
    if (data.empty()) throw makeError(path, el->GetLineNum(), "<ExternalLoads> names no <datafile>");
    const std::filesystem::path base = std::filesystem::absolute(path).parent_path();
    spec.dataFile = std::filesystem::path(data).is_absolute() ? data : (base / data).lexically_normal().string();
    if (const XMLElement* objs = xml::child(el, "objects"))
        for (const XMLElement* f = objs->FirstChildElement(); f; f = f->NextSiblingElement()) {
            if (std::string(f->Name()) != "ExternalForce")
                throw makeError(path, f->GetLineNum(), "<" + std::string(f->Name()) + "> in ExternalLoads is not supported");
            ExternalForceSpec s;
            s.name = xml::name(f);
            s.line = f->GetLineNum();
            s.appliedToBody = xml::childText(f, "applied_to_body");
            if (const auto v = xml::childText(f, "force_expressed_in_body"); !v.empty()) s.forceExpressedInBody = v;
            if (const auto v = xml::childText(f, "point_expressed_in_body"); !v.empty()) s.pointExpressedInBody = v;
            s.forceIdentifier = xml::childText(f, "force_identifier");
            s.pointIdentifier = xml::childText(f, "point_identifier");
            s.torqueIdentifier = xml::childText(f, "torque_identifier");
            if (s.appliedToBody.empty()) throw makeError(path, s.line, "ExternalForce '" + s.name + "' has no <applied_to_body>");
            if (s.forceIdentifier.empty() && s.torqueIdentifier.empty())
                throw makeError(path, s.line, "ExternalForce '" + s.name + "' identifies neither a force nor a torque");
            if (s.forceIdentifier.empty() && !s.pointIdentifier.empty())
                throw makeError(path, s.line, "ExternalForce '" + s.name + "' gives a point but no force");
            spec.forces.push_back(s);
        }
    return spec;
}

void writeExternalLoads(const std::string& path, const ExternalLoadsSpec& spec) {
    namespace fs = std::filesystem;
    const fs::path folder = fs::absolute(path).parent_path(), data = fs::absolute(spec.dataFile);
    const std::string dataName = data.parent_path() == folder ? data.filename().string() : data.string();
    std::ofstream out(path);
    if (!out) throw Error("cannot write " + path);
    out << "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40000\">\n"
        << "\t<ExternalLoads name=\"externalloads\">\n\t\t<objects>\n";
    for (const ExternalForceSpec& f : spec.forces) {
        out << "\t\t\t<ExternalForce name=\"" << f.name << "\">\n"
            << "\t\t\t\t<applied_to_body>" << f.appliedToBody << "</applied_to_body>\n"
            << "\t\t\t\t<force_expressed_in_body>" << f.forceExpressedInBody << "</force_expressed_in_body>\n"
            << "\t\t\t\t<point_expressed_in_body>" << f.pointExpressedInBody << "</point_expressed_in_body>\n"
            << "\t\t\t\t<force_identifier>" << f.forceIdentifier << "</force_identifier>\n"
            << "\t\t\t\t<point_identifier>" << f.pointIdentifier << "</point_identifier>\n"
            << "\t\t\t\t<torque_identifier>" << f.torqueIdentifier << "</torque_identifier>\n"
            << "\t\t\t\t<data_source_name>Unassigned</data_source_name>\n"
            << "\t\t\t</ExternalForce>\n";
    }
    out << "\t\t</objects>\n\t\t<groups />\n\t\t<datafile>" << dataName << "</datafile>\n\t</ExternalLoads>\n</OpenSimDocument>\n";
    if (!out) throw Error("cannot write " + path);
}

}  // namespace rtmsk
