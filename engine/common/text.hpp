#pragma once
// Text helpers shared by every reader: trimming, number tokens, tab splitting.
#include <cctype>
#include <charconv>
#include <cstdio>
#include <cstring>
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

// Number formatting for the tables we write, without printf's cost (it is
// most of a long trial's writing time): std::to_chars, no locale, no
// allocation. Each writes into out (kMaxNumberChars at least) and returns
// the end.
inline constexpr std::size_t kMaxNumberChars = 400;  // "%.8f" of 1e308 and its padding
// As printf("%*.*f", width, precision, v): fixed, right-aligned (inf, nan alike).
inline char* formatFixed(char* out, double v, int precision, int width) {
    char digits[kMaxNumberChars];
    const auto [end, ec] = std::to_chars(digits, digits + sizeof digits, v, std::chars_format::fixed, precision);
    const std::size_t n = ec == std::errc() ? static_cast<std::size_t>(end - digits)
                                            : static_cast<std::size_t>(std::snprintf(digits, sizeof digits, "%.*f", precision, v));
    const std::size_t pad = static_cast<std::size_t>(width) > n ? static_cast<std::size_t>(width) - n : 0;
    std::memset(out, ' ', pad);
    std::memcpy(out + pad, digits, n);
    return out + pad + n;
}
// The shortest text that reads back as exactly v (what "%.17g" promises, shorter).
inline char* formatShortest(char* out, double v) { return std::to_chars(out, out + kMaxNumberChars, v).ptr; }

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

// Row splitting, as views into `line` (valid while it is). `out` is reused:
// no allocation once it has grown to a row's width.

// Tab-separated, the spaces around each field trimmed, empty fields kept (a blank marker is an empty field).
inline void splitTabFields(std::string_view line, std::vector<std::string_view>& out) {
    out.clear();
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

// Runs of spaces and tabs separate the fields.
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

// A table row: by tabs when the line has one, else by runs of spaces.
inline void splitRowFields(std::string_view line, std::vector<std::string_view>& out) {
    if (line.find('\t') != std::string_view::npos) splitTabFields(line, out);
    else splitWhitespaceFields(line, out);
}

// The same as owned strings, for header lines.
inline std::vector<std::string> toStrings(const std::vector<std::string_view>& views) { return {views.begin(), views.end()}; }
inline std::vector<std::string> splitTabs(const std::string& line) {
    std::vector<std::string_view> v;
    splitTabFields(line, v);
    return toStrings(v);
}
inline std::vector<std::string> splitWhitespace(const std::string& line) {
    std::vector<std::string_view> v;
    splitWhitespaceFields(line, v);
    return toStrings(v);
}

inline bool isBlank(const std::string& line) { return line.find_first_not_of(" \t\r\n") == std::string::npos; }

// The shortest text that reads back as exactly the same double.
inline std::string formatShortest(double value) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, value);
    return std::string(buf, r.ptr);
}

// `digits` significant digits, for labels and ticks ("%.3g": 38.1, 1.2e+03).
inline std::string formatSignificant(double value, int digits) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%.*g", digits, value);
    return buf;
}

}  // namespace rtmsk::text
