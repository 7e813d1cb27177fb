#pragma once
// Small helpers over tinyxml2 that turn every malformed value into an
// rtmsk::Error carrying the file and line of the offending element.
#include <tinyxml2.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common/error.hpp"
#include "common/text.hpp"

namespace rtmsk::xml {

using text::parseDoubleToken;
using text::trim;

struct Source {
    std::string file;
};

inline Error errorAt(const Source& src, const tinyxml2::XMLElement* el, const std::string& message) {
    return makeError(src.file, el ? el->GetLineNum() : 0, message);
}

inline std::string text(const tinyxml2::XMLElement* el) {
    if (!el || !el->GetText()) return {};
    return trim(el->GetText());
}

inline const tinyxml2::XMLElement* child(const tinyxml2::XMLElement* el, const char* name) {
    return el ? el->FirstChildElement(name) : nullptr;
}

inline std::string childText(const tinyxml2::XMLElement* el, const char* name) { return text(child(el, name)); }

inline std::string name(const tinyxml2::XMLElement* el) {
    const char* n = el->Attribute("name");
    return n ? std::string(n) : std::string();
}

// Which non-finite numbers an element may hold. NaN never: it is always a
// broken file. Infinity only where OpenSim uses it (a constraint weight, an
// unbounded range).
enum class NonFinite { Refused, InfinityAllowed };
inline constexpr double kLargestModelValue = 1e12;

inline std::vector<double> doubles(const Source& src, const tinyxml2::XMLElement* el, NonFinite allowed = NonFinite::Refused) {
    std::vector<double> values;
    const std::string s = text(el);
    std::size_t pos = 0;
    while (pos < s.size()) {
        while (pos < s.size() && std::isspace(static_cast<unsigned char>(s[pos]))) ++pos;
        if (pos >= s.size()) break;
        std::size_t end = pos;
        while (end < s.size() && !std::isspace(static_cast<unsigned char>(s[end]))) ++end;
        double v;
        const std::string token = s.substr(pos, end - pos);
        if (!parseDoubleToken(token, v))
            throw errorAt(src, el, "<" + std::string(el->Name()) + "> holds '" + token + "', which is not a number");
        if (std::isnan(v) || (std::isinf(v) && allowed == NonFinite::Refused))
            throw errorAt(src, el, "<" + std::string(el->Name()) + "> holds '" + token + "': it must be a finite number");
        // Finite but beyond anything a model holds (the largest are muscle
        // and spring stiffnesses, around 1e8): a broken file, and sums of
        // such values overflow into NaN far from here.
        if (std::isfinite(v) && std::abs(v) > kLargestModelValue)
            throw errorAt(src, el, "<" + std::string(el->Name()) + "> holds '" + token + "': no value of a model is that large (over 1e12); a broken file?");
        values.push_back(v);
        pos = end;
    }
    return values;
}

inline double number(const Source& src, const tinyxml2::XMLElement* el, NonFinite allowed = NonFinite::Refused) {
    const auto v = doubles(src, el, allowed);
    if (v.size() != 1)
        throw errorAt(src, el, "<" + std::string(el ? el->Name() : "?") + "> must hold one number, it holds " +
                                   std::to_string(v.size()));
    return v[0];
}

inline double childNumber(const Source& src, const tinyxml2::XMLElement* el, const char* name, double fallback) {
    const auto* c = child(el, name);
    return c && !text(c).empty() ? number(src, c) : fallback;
}

// A location, orientation, axis or inertia: lengths in m, angles in rad, kg m^2.
inline constexpr double kLargestGeometryValue = 1e4;  // 10 km, 1e4 rad, 1e4 kg m^2
inline Eigen::Vector3d vec3(const Source& src, const tinyxml2::XMLElement* el) {
    const auto v = doubles(src, el);
    if (v.size() != 3)
        throw errorAt(src, el, "<" + std::string(el->Name()) + "> must hold 3 numbers, it holds " +
                                   std::to_string(v.size()));
    for (double x : v)
        if (std::abs(x) > kLargestGeometryValue)
            throw errorAt(src, el, "<" + std::string(el->Name()) + "> holds " + text(el) +
                                       ": no length, angle or inertia of a body is that large (over 1e4 m, rad or kg m^2); a broken file?");
    return {v[0], v[1], v[2]};
}

inline Eigen::Vector3d childVec3(const Source& src, const tinyxml2::XMLElement* el, const char* name,
                                 const Eigen::Vector3d& fallback = Eigen::Vector3d::Zero()) {
    const auto* c = child(el, name);
    return c && !text(c).empty() ? vec3(src, c) : fallback;
}

inline bool boolean(const Source& src, const tinyxml2::XMLElement* el, bool fallback) {
    if (!el) return fallback;
    std::string t = text(el);
    for (auto& ch : t) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (t.empty()) return fallback;
    if (t == "true" || t == "1" || t == "yes") return true;
    if (t == "false" || t == "0" || t == "no") return false;
    throw errorAt(src, el, "<" + std::string(el->Name()) + "> must be true or false, not '" + t + "'");
}

inline const tinyxml2::XMLElement& getRoot(const tinyxml2::XMLDocument& doc, const std::string& path) {
    const tinyxml2::XMLElement* root = doc.RootElement();
    if (!root) throw makeError(path, 1, "the document has no root element (an empty file, or only a declaration or comments)");
    return *root;
}

// The last component of an OpenSim component path ("/bodyset/femur_r" -> "femur_r").
inline std::string lastPathComponent(const std::string& path) {
    std::string p = trim(path);
    while (!p.empty() && p.back() == '/') p.pop_back();
    const auto slash = p.find_last_of('/');
    return slash == std::string::npos ? p : p.substr(slash + 1);
}

// What an element names by <tag> (legacy files) or <socket_tag> (4.x, a
// component path): the named component, "" when neither is there.
inline std::string childReference(const tinyxml2::XMLElement* el, const std::string& tag) {
    const std::string legacy = lastPathComponent(childText(el, tag.c_str()));
    return legacy.empty() ? lastPathComponent(childText(el, ("socket_" + tag).c_str())) : legacy;
}

// A file named in a setup, relative to the setup's folder; "" or OpenSim's
// "Unassigned" mean none. Setups written on Windows separate folders with
// '\\' (the gait2392 joint-reaction tutorial's forces_file): read as '/'.
inline std::string resolveFile(const std::filesystem::path& base, const std::string& file) {
    std::string named = trim(file);
    if (named.empty() || named == "Unassigned") return {};
    for (char& c : named)
        if (c == '\\') c = '/';
    const std::filesystem::path p(named);
    return (p.is_absolute() ? p : base / p).lexically_normal().string();
}

// Loads a document and returns its root element, turning parse failures and
// a document without one (only a declaration or a comment) into an error with
// file and line.
inline const tinyxml2::XMLElement& loadDocument(tinyxml2::XMLDocument& doc, const std::string& path) {
    const auto rc = doc.LoadFile(path.c_str());
    if (rc == tinyxml2::XML_ERROR_FILE_NOT_FOUND || rc == tinyxml2::XML_ERROR_FILE_COULD_NOT_BE_OPENED)
        throw makeError(path, 0, "cannot open file");
    if (rc != tinyxml2::XML_SUCCESS && rc != tinyxml2::XML_ERROR_EMPTY_DOCUMENT)
        throw makeError(path, doc.ErrorLineNum(), std::string("malformed XML: ") + doc.ErrorStr());
    return getRoot(doc, path);
}

// The document's element `tag`: the root itself, or a child of it (OpenSim
// wraps its objects in <OpenSimDocument>); else an error naming the file and
// what it should have been ("an ID setup file").
inline const tinyxml2::XMLElement& findDocumentElement(const tinyxml2::XMLElement& root, const std::string& path, const char* tag,
                                                        const char* what) {
    if (std::string(root.Name()) == tag) return root;
    if (const tinyxml2::XMLElement* el = root.FirstChildElement(tag)) return *el;
    throw makeError(path, root.GetLineNum(), std::string("no <") + tag + "> element: not " + what);
}
// A setup file's tool element (<InverseDynamicsTool>, <AnalyzeTool>, ...), loaded.
inline const tinyxml2::XMLElement& loadToolElement(tinyxml2::XMLDocument& doc, const std::string& path, const char* tag, const char* what) {
    return findDocumentElement(loadDocument(doc, path), path, tag, what);
}

// ---- editing a document (parsers/osim/osim_document.hpp) ----
inline tinyxml2::XMLElement* firstChild(tinyxml2::XMLElement* el, const char* name) { return el ? el->FirstChildElement(name) : nullptr; }
// An OpenSim set's <objects>.
inline tinyxml2::XMLElement* objectsOf(tinyxml2::XMLElement* set) { return firstChild(set, "objects"); }
template <class Fn>
void forEachChild(tinyxml2::XMLElement* parent, Fn&& fn) {
    for (tinyxml2::XMLElement* c = parent ? parent->FirstChildElement() : nullptr; c; c = c->NextSiblingElement()) fn(c);
}
inline tinyxml2::XMLElement* childOrNew(tinyxml2::XMLDocument& doc, tinyxml2::XMLElement* parent, const char* tag) {
    if (tinyxml2::XMLElement* c = parent->FirstChildElement(tag)) return c;
    return parent->InsertEndChild(doc.NewElement(tag))->ToElement();
}
// Numbers written as the shortest text that reads back to the same double.
inline void setNumbers(tinyxml2::XMLElement* el, const double* v, int n) {
    std::string s;
    for (int i = 0; i < n; ++i) s += (i ? " " : "") + text::formatShortest(v[i]);
    el->SetText(s.c_str());
}
inline void setVec3(tinyxml2::XMLElement* el, const Eigen::Vector3d& v) { setNumbers(el, v.data(), 3); }
inline void setNumber(tinyxml2::XMLElement* el, double v) { setNumbers(el, &v, 1); }

}  // namespace rtmsk::xml
