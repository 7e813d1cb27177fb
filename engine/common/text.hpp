#pragma once
// Text helpers shared by every reader: trimming, number tokens, tab splitting.
#include <cctype>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

namespace rtmsk::text {

inline std::string trim(const std::string& s) {
    const auto first = s.find_first_not_of(" \t\r\n");
    if (first == std::string::npos) return {};
    const auto last = s.find_last_not_of(" \t\r\n");
    return s.substr(first, last - first + 1);
}

inline bool parseDoubleToken(const std::string& token, double& out) {
    if (token.empty()) return false;
    std::string lower;
    for (char ch : token) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (lower == "inf" || lower == "infinity" || lower == "+inf") { out = std::numeric_limits<double>::infinity(); return true; }
    if (lower == "-inf" || lower == "-infinity") { out = -std::numeric_limits<double>::infinity(); return true; }
    if (lower == "nan") { out = std::numeric_limits<double>::quiet_NaN(); return true; }
    char* end = nullptr;
    out = std::strtod(token.c_str(), &end);
    return end && *end == '\0';
}

inline void stripCarriageReturn(std::string& line) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
}

// Tab-separated fields, keeping empty fields (a blank marker is an empty field).
inline std::vector<std::string> splitTabs(const std::string& line) {
    std::vector<std::string> out;
    std::size_t start = 0;
    while (true) {
        const auto tab = line.find('\t', start);
        out.push_back(line.substr(start, tab == std::string::npos ? std::string::npos : tab - start));
        if (tab == std::string::npos) break;
        start = tab + 1;
    }
    for (auto& f : out) {
        const auto a = f.find_first_not_of(' ');
        const auto b = f.find_last_not_of(' ');
        f = a == std::string::npos ? std::string() : f.substr(a, b - a + 1);
    }
    return out;
}

inline std::vector<std::string> splitWhitespace(const std::string& line) {
    std::vector<std::string> out;
    std::size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
        if (i >= line.size()) break;
        std::size_t j = i;
        while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
        out.push_back(line.substr(i, j - i));
        i = j;
    }
    return out;
}

inline bool isBlank(const std::string& line) { return line.find_first_not_of(" \t\r\n") == std::string::npos; }

}  // namespace rtmsk::text
