#pragma once
// What the benchmarks share: where the data is, running a command for its
// output, and reading numbers out of what it printed.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sys/wait.h>
#include <regex>
#include <string>
#include <vector>

#include "machine_info.hpp"

namespace rtmsk::bench {

// A benchmark's command line, its options declared once: --help lists them
// with their defaults, and an unknown option, a missing value or a number
// that is not one is refused by name (exit 2) instead of running a
// benchmark that was not asked for.
class CommandLine {
public:
    struct Option {
        const char* name;      // "--frames"
        const char* fallback;  // as typed on the command line
        const char* what;
    };
    CommandLine(int argc, char** argv, const char* summary, std::vector<Option> options) : options_(std::move(options)) {
        const std::string program = std::strrchr(argv[0], '/') ? std::strrchr(argv[0], '/') + 1 : argv[0];
        for (const Option& o : options_) values_.emplace_back(o.fallback);
        for (int i = 1; i < argc; ++i) {
            const std::string arg = argv[i];
            if (arg == "--help" || arg == "-h") {
                std::printf("%s: %s\n\noptions:\n", program.c_str(), summary);
                for (const Option& o : options_)
                    std::printf("  %-22s %s%s%s\n", o.name, o.what, *o.fallback ? "; default " : "", o.fallback);
                std::printf("\nRTMSK_DATA names the shared data (default %s).\n", RTMSK_DEFAULT_DATA);
                std::exit(0);
            }
            const std::size_t k = find(arg);
            if (k == options_.size()) fail(program, "unknown option '" + arg + "' (" + program + " --help lists them)");
            if (i + 1 >= argc) fail(program, arg + " needs a value");
            values_[k] = argv[++i];
        }
        program_ = program;
    }
    const std::string& getText(const char* name) const { return values_.at(find(name)); }
    double getNumber(const char* name) const {
        const std::string& v = getText(name);
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        if (v.empty() || *end || !std::isfinite(x)) fail(program_, std::string(name) + " takes a number, not '" + v + "'");
        return x;
    }
    // One of `choices` ("" among them where the option may be left out).
    const std::string& getChoice(const char* name, const std::vector<std::string>& choices) const {
        const std::string& v = getText(name);
        if (std::find(choices.begin(), choices.end(), v) != choices.end()) return v;
        std::string list;
        for (const std::string& c : choices)
            if (!c.empty()) list += (list.empty() ? "" : ", ") + c;
        fail(program_, std::string(name) + " is one of " + list + ", not '" + v + "'");
    }
    int getInt(const char* name) const {
        const double x = getNumber(name);
        if (x != std::floor(x) || std::abs(x) > 1e9)
            fail(program_, std::string(name) + " takes a whole number, not '" + getText(name) + "'");
        return static_cast<int>(x);
    }

    // Every benchmark starts alike: the machine printed (its numbers mean
    // nothing without it), then pinned to --pin where it takes one.
    void begin() const;

private:
    std::size_t find(const std::string& name) const {
        std::size_t k = 0;
        while (k < options_.size() && name != options_[k].name) ++k;
        return k;
    }
    [[noreturn]] static void fail(const std::string& program, const std::string& why) {
        std::fprintf(stderr, "%s: %s\n", program.c_str(), why.c_str());
        std::exit(2);
    }
    std::vector<Option> options_;
    std::vector<std::string> values_;
    std::string program_;
};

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

// The command's standard output; its exit status in *status when given (-1: it could not run).
inline std::string runCapturingOutput(const std::string& command, int* status = nullptr) {
    FILE* p = popen(command.c_str(), "r");
    std::string out;
    char buf[4096];
    while (p && std::fgets(buf, sizeof buf, p)) out += buf;
    const int raw = p ? pclose(p) : -1;
    if (status) *status = raw == -1 ? -1 : WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
    return out;
}

// A command (a shell line, stderr with its output) that fails is the
// benchmark's failure: said, with the end of its output, and the benchmark
// exits 1, rather than printing -1 in a table.
inline std::string runOrExit(const std::string& command) {
    int status = 0;
    const std::string out = runCapturingOutput("{ " + command + "; } 2>&1", &status);
    if (status != 0) {
        std::fprintf(stderr, "\nbenchmark: '%s' failed (status %d):\n%s\n", command.c_str(), status,
                     out.substr(out.size() > 2000 ? out.size() - 2000 : 0).c_str());
        std::exit(1);
    }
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

inline void CommandLine::begin() const {
    printMachine();
    if (find("--pin") < options_.size()) pinTo(getInt("--pin"));
}

// The option of every benchmark that times one core.
inline const CommandLine::Option kPinOption{"--pin", "-1", "the CPU to run on, -1 for none"};

// A benchmark's main: its command line, begin(), then body(args), whose
// return is the exit status; an error (missing data, a broken file) is
// said with the benchmark's name, and the status is 1.
template <class Body>
int runBenchmark(int argc, char** argv, const char* summary, std::vector<CommandLine::Option> options, Body body) {
    const CommandLine args(argc, argv, summary, std::move(options));
    args.begin();
    try {
        return body(args);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%s: %s\n", std::strrchr(argv[0], '/') ? std::strrchr(argv[0], '/') + 1 : argv[0], e.what());
        return 1;
    }
}

}  // namespace rtmsk::bench
