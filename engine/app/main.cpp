// rtmsk: real-time musculoskeletal engine. This file dispatches the command table's commands (commands.hpp),
// and holds the helpers every command shares.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include <algorithm>

#include "cli.hpp"
#include "commands.hpp"
#include "common/error.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk::cli {

Percentiles calcPercentiles(std::vector<double> v) {
    Percentiles p;
    if (v.empty()) return p;
    std::sort(v.begin(), v.end());
    const auto at = [&](double q) { return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))]; };
    p.p50 = at(0.5), p.p99 = at(0.99), p.p999 = at(0.999), p.max = v.back();
    return p;
}

double getNumber(const Flags& flags, const std::string& key) {
    double v;
    if (!text::parseDoubleToken(flags.get(key), v)) throw Error("--" + key + " needs a number, got '" + flags.get(key) + "'");
    return v;
}

double getNumber(const Flags& flags, const std::string& key, double lowest, double highest) {
    const double v = getNumber(flags, key);
    if (!(v >= lowest && v <= highest))
        throw Error("--" + key + " takes a number from " + text::formatShortest(lowest) + " to " + text::formatShortest(highest) + ", not '" + flags.get(key) + "'");
    return v;
}

void printWarnings(const std::vector<std::string>& warnings, bool quiet) {
    for (const std::string& w : warnings) {
        const bool fromLoader = w.find(": warning: ") != std::string::npos;
        if (fromLoader && quiet) continue;
        std::fprintf(stderr, "%s%s\n", fromLoader ? "" : "warning: ", w.c_str());
    }
}

std::optional<std::pair<double, double>> parseTimeRange(const Flags& flags) {
    if (!flags.has("time-range")) return std::nullopt;
    const std::string tr = flags.get("time-range");
    const auto comma = tr.find(',');
    double a = 0, b = 0;
    if (comma == std::string::npos || !text::parseDoubleToken(tr.substr(0, comma), a) || !text::parseDoubleToken(tr.substr(comma + 1), b))
        throw Error("--time-range needs 't0,t1', got '" + tr + "'");
    return std::pair{a, b};
}

}  // namespace rtmsk::cli

int main(int argc, char** argv) {
    using namespace rtmsk::cli;
    if (argc < 2) {
        std::fputs(formatUsage().c_str(), stderr);
        return 2;
    }
    const std::string name = argv[1];
    const CommandSpec* command = findCommand(name == "--help" || name == "-h" ? "help" : name == "--version" ? "version" : name);
    if (!command) {
        std::fprintf(stderr, "rtmsk: unknown command '%s'\n\n%s", name.c_str(), formatUsage().c_str());
        return 2;
    }
    for (int i = 2; i < argc; ++i)
        if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
            std::fputs(formatHelp(*command).c_str(), stdout);
            return 0;
        }
    try {
        return command->run(parseFlags(*command, argc - 2, argv + 2));
    } catch (const std::exception& e) {
        std::fprintf(stderr, "rtmsk %s: error: %s\n", name.c_str(), e.what());
        return 1;
    }
}
