#pragma once
// Text helpers shared by every reader: trimming, number tokens, tab splitting.
#include <cctype>
#include <charconv>
#include <cstdlib>
#include <limits>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

namespace rtmsk::text {

inline std::string trim(const std::string& s) {
    const auto first = s.find_first_not_of(" \t\r\n");
    if (first == std::string::npos) return {};
    const auto last = s.find_last_not_of(" \t\r\n");
    return s.substr(first, last - first + 1);
}

// The whole token as a number: decimal or exponent form, inf, infinity or
// nan in any case, an optional sign. std::from_chars: no allocation and no
// locale (strtod reads "1,5" as 1 under a German locale), and several times faster.
inline bool parseDoubleToken(std::string_view token, double& out) {
    if (!token.empty() && token.front() == '+') token.remove_prefix(1);  // from_chars takes no '+'
    if (token.empty()) return false;
    const char* end = token.data() + token.size();
    const auto [ptr, ec] = std::from_chars(token.data(), end, out);
    if (ec == std::errc::result_out_of_range && ptr == end) {  // rare: strtod's answer (infinity, or 0 / subnormal)
        const std::string copy(token);
        out = std::strtod(copy.c_str(), nullptr);
        return true;
    }
    return ec == std::errc() && ptr == end;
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

// Runs of spaces and tabs separate the fields, as views into `line`; `out` is reused.
inline void splitWhitespaceFields(std::string_view line, std::vector<std::string_view>& out) {
    out.clear();
    for (std::size_t i = 0; i < line.size();) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
        if (i >= line.size()) break;
        std::size_t j = i;
        while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
        out.push_back(line.substr(i, j - i));
        i = j;
    }
}

// The fields of a table row, as views into `line` (valid while it is):
// tab-separated with the spaces around each field trimmed when the line has
// a tab, else separated by runs of spaces. `out` is reused: no allocation
// once it has grown to a row's width.
inline void splitRowFields(std::string_view line, std::vector<std::string_view>& out) {
    out.clear();
    if (line.find('\t') != std::string_view::npos) {
        for (std::size_t start = 0;;) {
            const auto tab = line.find('\t', start);
            std::string_view f = line.substr(start, tab == std::string_view::npos ? std::string_view::npos : tab - start);
            while (!f.empty() && f.front() == ' ') f.remove_prefix(1);
            while (!f.empty() && f.back() == ' ') f.remove_suffix(1);
            out.push_back(f);
            if (tab == std::string_view::npos) return;
            start = tab + 1;
        }
    }
    splitWhitespaceFields(line, out);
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
