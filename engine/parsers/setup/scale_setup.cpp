#include "parsers/setup/scale_setup.hpp"

#include <filesystem>
#include <fstream>
#include <memory>

#include "common/error.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk {

using tinyxml2::XMLElement;
namespace fs = std::filesystem;

namespace {

// A set given by reference (<MeasurementSet file="x.xml"/>) is read from that
// file, whose root is either the set or an OpenSimDocument holding it.
struct SetElement {
    std::unique_ptr<tinyxml2::XMLDocument> doc;  // keeps a referenced file's elements alive
    const XMLElement* element = nullptr;
    std::string file;
};

SetElement resolveSet(const XMLElement* el, const fs::path& base, const std::string& setupFile) {
    SetElement set;
    set.element = el;
    set.file = setupFile;
    const char* ref = el ? el->Attribute("file") : nullptr;
    if (!ref || xml::trim(ref).empty() || xml::trim(ref) == "Unassigned") return set;
    set.file = xml::resolveFile(base, xml::trim(ref));
    set.doc = std::make_unique<tinyxml2::XMLDocument>();
    const XMLElement* root = &xml::loadDocument(*set.doc, set.file);
    if (std::string(root->Name()) == "OpenSimDocument") root = root->FirstChildElement(el->Name());
    if (!root || std::string(root->Name()) != el->Name())
        throw makeError(set.file, 1, std::string("no <") + el->Name() + "> element (named by " + setupFile + ")");
    set.element = root;
    return set;
}

std::pair<double, double> readTimeRange(const xml::Source& src, const XMLElement* parent) {
    const auto* tr = xml::child(parent, "time_range");
    if (!tr || xml::text(tr).empty()) return {-1, -1};
    const auto v = xml::doubles(src, tr);
    if (v.size() != 2) throw xml::errorAt(src, tr, "<time_range> needs two times");
    return {std::min(v[0], v[1]), std::max(v[0], v[1])};
}

std::vector<SegmentScale> readScales(const xml::Source& src, const XMLElement* set) {
    std::vector<SegmentScale> scales;
    const auto* objs = xml::child(set, "objects");
    for (const XMLElement* s = objs ? objs->FirstChildElement("Scale") : nullptr; s; s = s->NextSiblingElement("Scale")) {
        SegmentScale scale;
        scale.segment = xml::childText(s, "segment");
        if (scale.segment.empty()) throw xml::errorAt(src, s, "<Scale> names no <segment>");
        scale.factors = xml::childVec3(src, s, "scales", Eigen::Vector3d::Ones());
        scale.apply = xml::boolean(src, xml::child(s, "apply"), true);
        scales.push_back(scale);
    }
    return scales;
}

std::vector<MeasurementSpec> readMeasurements(const xml::Source& src, const XMLElement* set) {
    std::vector<MeasurementSpec> out;
    const auto* objs = xml::child(set, "objects");
    for (const XMLElement* m = objs ? objs->FirstChildElement("Measurement") : nullptr; m; m = m->NextSiblingElement("Measurement")) {
        MeasurementSpec spec;
        spec.name = xml::name(m);
        spec.apply = xml::boolean(src, xml::child(m, "apply"), true);
        const auto* pairs = xml::child(xml::child(m, "MarkerPairSet"), "objects");
        for (const XMLElement* p = pairs ? pairs->FirstChildElement("MarkerPair") : nullptr; p; p = p->NextSiblingElement("MarkerPair")) {
            const auto names = text::splitWhitespace(xml::childText(p, "markers"));
            if (names.size() != 2)
                throw xml::errorAt(src, p, "measurement '" + spec.name + "': a <MarkerPair> needs two marker names, it has " +
                                               std::to_string(names.size()));
            spec.markerPairs.emplace_back(names[0], names[1]);
        }
        const auto* bodies = xml::child(xml::child(m, "BodyScaleSet"), "objects");
        for (const XMLElement* b = bodies ? bodies->FirstChildElement("BodyScale") : nullptr; b; b = b->NextSiblingElement("BodyScale")) {
            const std::string axes = xml::childText(b, "axes");
            for (const auto& a : text::splitWhitespace(axes))
                if (a != "X" && a != "Y" && a != "Z" && a != "x" && a != "y" && a != "z")
                    throw xml::errorAt(src, b, "measurement '" + spec.name + "': <axes> of body '" + xml::name(b) + "' holds '" + a +
                                                   "'; use X, Y and Z");
            spec.bodyAxes.emplace_back(xml::name(b), axes);
        }
        out.push_back(spec);
    }
    return out;
}

std::string outputFile(const fs::path& base, const XMLElement* parent, const char* tag) {
    return xml::resolveFile(base, xml::childText(parent, tag));
}

}  // namespace

ScaleSetup readScaleSetup(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* tool = &xml::loadToolElement(doc, path, "ScaleTool", "a scale setup file");
    const xml::Source src{path};
    const fs::path base = fs::absolute(fs::path(path)).parent_path();
    ScaleSetup s;
    s.setupFile = path;
    s.toolName = xml::name(tool);
    s.mass = xml::childNumber(src, tool, "mass", -1.0);
    // -1 is OpenSim's "unassigned" (the generic masses kept); another mass that no subject has is a typo, never silently ignored.
    if (s.mass != -1.0 && !(s.mass > 0 && s.mass <= 500))
        throw makeError(path, xml::child(tool, "mass") ? xml::child(tool, "mass")->GetLineNum() : 0,
                        "<mass> " + std::to_string(s.mass) + " kg: give the subject's mass (more than 0, up to 500 kg), or -1 to keep the generic "
                        "model's masses");

    const XMLElement* maker = xml::child(tool, "GenericModelMaker");
    s.modelFile = xml::resolveFile(base, xml::childText(maker, "model_file"));
    s.markerSetFile = xml::resolveFile(base, xml::childText(maker, "marker_set_file"));

    if (const XMLElement* scaler = xml::child(tool, "ModelScaler")) {
        s.scalerApply = xml::boolean(src, xml::child(scaler, "apply"), true);
        s.scalingOrder = text::splitWhitespace(xml::childText(scaler, "scaling_order"));
        for (const auto& step : s.scalingOrder)
            if (step != "measurements" && step != "manualScale")
                throw xml::errorAt(src, xml::child(scaler, "scaling_order"),
                                   "<scaling_order> holds '" + step + "'; expected 'measurements' and/or 'manualScale'");
        if (const auto* ms = xml::child(scaler, "MeasurementSet")) {
            const SetElement set = resolveSet(ms, base, path);
            s.measurements = readMeasurements(xml::Source{set.file}, set.element);
        }
        if (const auto* ss = xml::child(scaler, "ScaleSet")) {
            const SetElement set = resolveSet(ss, base, path);
            s.manualScales = readScales(xml::Source{set.file}, set.element);
        }
        s.scalerMarkerFile = xml::resolveFile(base, xml::childText(scaler, "marker_file"));
        s.scalerTimeRange = readTimeRange(src, scaler);
        s.preserveMassDistribution = xml::boolean(src, xml::child(scaler, "preserve_mass_distribution"), false);
        s.scaledModelFile = outputFile(base, scaler, "output_model_file");
        s.scaleSetFile = outputFile(base, scaler, "output_scale_file");
    } else {
        s.scalerApply = false;
    }

    if (const XMLElement* placer = xml::child(tool, "MarkerPlacer")) {
        s.placerApply = xml::boolean(src, xml::child(placer, "apply"), true);
        if (const auto* ts = xml::child(placer, "IKTaskSet")) {
            const SetElement set = resolveSet(ts, base, path);
            s.placerTasks = readIkTaskSetElement(set.file, set.element);
        }
        s.placerMarkerFile = xml::resolveFile(base, xml::childText(placer, "marker_file"));
        s.placerCoordinateFile = xml::resolveFile(base, xml::childText(placer, "coordinate_file"));
        s.placerTimeRange = readTimeRange(src, placer);
        s.placedModelFile = outputFile(base, placer, "output_model_file");
        s.placedMotionFile = outputFile(base, placer, "output_motion_file");
        s.placedMarkerFile = outputFile(base, placer, "output_marker_file");
        s.maxMarkerMovement = xml::childNumber(src, placer, "max_marker_movement", -1.0);
    } else {
        s.placerApply = false;
    }
    return s;
}

std::vector<SegmentScale> readScaleSet(const std::string& path) {
    tinyxml2::XMLDocument doc;
    const XMLElement* root = &xml::loadDocument(doc, path);
    if (std::string(root->Name()) == "OpenSimDocument") root = root->FirstChildElement("ScaleSet");
    if (!root || std::string(root->Name()) != "ScaleSet") throw makeError(path, 1, "no <ScaleSet> element");
    return readScales(xml::Source{path}, root);
}

void writeScaleSet(const std::string& path, const std::vector<SegmentScale>& scales) {
    std::ofstream out(path);
    if (!out) throw makeError(path, 0, "cannot write the scale set");
    out << "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40000\">\n\t<ScaleSet name=\"ScaleSet\">\n\t\t<objects>\n";
    for (const auto& s : scales) {
        out << "\t\t\t<Scale>\n\t\t\t\t<scales>";
        for (int k = 0; k < 3; ++k) out << ' ' << text::formatShortest(s.factors[k]);
        out << "</scales>\n\t\t\t\t<segment>" << s.segment << "</segment>\n\t\t\t\t<apply>" << (s.apply ? "true" : "false")
            << "</apply>\n\t\t\t</Scale>\n";
    }
    out << "\t\t</objects>\n\t\t<groups />\n\t</ScaleSet>\n</OpenSimDocument>\n";
    if (!out) throw makeError(path, 0, "writing the scale set failed");
}

}  // namespace rtmsk
