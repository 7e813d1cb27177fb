#include "parsers/setup/id_setup.hpp"

#include <filesystem>
#include <sstream>

#include "common/error.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk {

using tinyxml2::XMLElement;
namespace fs = std::filesystem;

IdSetup readIdSetup(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* tool = &xml::loadToolElement(doc, path, "InverseDynamicsTool", "an ID setup file");
    const xml::Source src{path};
    const fs::path base = fs::absolute(path).parent_path();
    const auto resolve = xml::resolveFile;
    IdSetup s;
    s.setupFile = path;
    s.toolName = xml::name(tool);
    s.modelFile = resolve(base, xml::childText(tool, "model_file"));
    s.coordinatesFile = resolve(base, xml::childText(tool, "coordinates_file"));
    s.externalLoadsFile = resolve(base, xml::childText(tool, "external_loads_file"));
    const fs::path results = base / xml::childText(tool, "results_directory");
    std::string out = xml::childText(tool, "output_gen_force_file");
    if (out.empty()) out = "inverse_dynamics.sto";
    if (fs::path(out).extension().empty()) out += ".sto";
    s.outputFile = resolve(results, out);
    if (const auto* tr = xml::child(tool, "time_range"); tr && !xml::text(tr).empty()) {
        const auto v = xml::doubles(src, tr);
        if (v.size() != 2 || v[0] > v[1]) throw xml::errorAt(src, tr, "<time_range> needs two increasing times");
        s.timeRange = std::pair{v[0], v[1]};
    }
    s.cutoffHz = xml::childNumber(src, tool, "lowpass_cutoff_frequency_for_coordinates", -1.0);
    if (const auto* d = xml::child(tool, "coordinates_in_degrees")) s.coordinatesInDegrees = xml::boolean(src, d, true);
    if (const auto* e = xml::child(tool, "forces_to_exclude"); e && e->GetText()) {
        std::istringstream words(e->GetText());
        for (std::string w; words >> w;) s.forcesToExclude.push_back(w);
    }
    if (s.coordinatesFile.empty()) throw makeError(path, tool->GetLineNum(), "no <coordinates_file>");
    return s;
}

}  // namespace rtmsk
