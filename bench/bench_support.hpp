#pragma once
// What the benchmarks share: where the data is, running a command for its
// output, and reading numbers out of what it printed.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <regex>
#include <string>
#include <vector>

namespace rtmsk::bench {

// The value after "--name" on the command line, or the fallback.
inline double getOption(int argc, char** argv, const std::string& name, double fallback) {
    for (int i = 1; i + 1 < argc; ++i)
        if (name == argv[i]) return std::atof(argv[i + 1]);
    return fallback;
}

// Median, 99th percentile and mean of a set of timings.
struct Stats {
    double median = 0, p99 = 0, mean = 0;
    int n = 0;
};
inline Stats summarize(std::vector<double> v) {
    Stats s;
    if (v.empty()) return s;
    s.n = static_cast<int>(v.size());
    std::sort(v.begin(), v.end());
    s.median = v[v.size() / 2];
    s.p99 = v[std::min(v.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(v.size())))];
    for (double x : v) s.mean += x / static_cast<double>(v.size());
    return s;
}

// RTMSK_DATA, or the default the build was configured with.
inline std::string findDataDir() {
    const char* env = std::getenv("RTMSK_DATA");
    return env && *env ? env : RTMSK_DEFAULT_DATA;
}

inline std::string runCapturingOutput(const std::string& command) {
    FILE* p = popen(command.c_str(), "r");
    std::string out;
    char buf[4096];
    while (p && std::fgets(buf, sizeof buf, p)) out += buf;
    if (p) pclose(p);
    return out;
}

// The first number group of `re` in `out`, or -1 when it is not there.
inline double findNumber(const std::string& out, const std::string& re) {
    std::smatch m;
    return std::regex_search(out, m, std::regex(re)) ? std::stod(m[1]) : -1;
}

// One row of the run summary's latency table: p50, p99, p99.9, max (us).
struct SpanRow {
    double p50 = -1, p99 = -1, p999 = -1, max = -1;
};
inline SpanRow findSpan(const std::string& out, const std::string& span) {
    std::smatch m;
    const std::string n = " +([0-9.]+)";
    if (!std::regex_search(out, m, std::regex("\n +" + span + n + n + n + n))) return {};
    return {std::stod(m[1]), std::stod(m[2]), std::stod(m[3]), std::stod(m[4])};
}

}  // namespace rtmsk::bench
