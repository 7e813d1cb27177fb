// rtmsk: real-time musculoskeletal engine. This file only dispatches subcommands.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "cli.hpp"
#include "common/error.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk::cli {

Flags parseFlags(int argc, char** argv, const std::vector<std::string>& valueFlags, const std::vector<std::string>& switches) {
    Flags f;
    for (int i = 0; i < argc; ++i) {
        const std::string a = argv[i];
        auto is = [&](const std::vector<std::string>& list) {
            for (const auto& s : list)
                if (a == "--" + s) return true;
            return false;
        };
        if (is(valueFlags)) {
            if (i + 1 >= argc) throw Error("option " + a + " needs a value");
            f.values[a.substr(2)] = argv[++i];
        } else if (is(switches)) {
            f.values[a.substr(2)] = "1";
        } else {
            throw Error("unknown option '" + a + "' (try rtmsk help)");
        }
    }
    return f;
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

namespace {
void printUsage() {
    std::puts(
        "rtmsk - real-time musculoskeletal engine\n"
        "\n"
        "usage:\n"
        "  rtmsk demo [--seconds 5]         the whole pipeline on the embedded model with the synthetic driver\n"
        "  rtmsk ik --setup <ik_setup.xml>  OpenSim IK setup, run as OpenSim's IK tool would\n"
        "  rtmsk ik --model <m.osim> --trc <markers.trc> [--tasks <tasks.xml>] --out <result.mot>\n"
        "           [--accuracy 1e-5] [--constraint-weight inf] [--time-range t0 t1 (as 't0,t1')]\n"
        "           [--report-errors] [--report-marker-locations] [--quiet]\n"
        "  rtmsk id --setup <id_setup.xml>  OpenSim ID setup, run as OpenSim's ID tool would\n"
        "  rtmsk id --model <m.osim> --coordinates <ik.mot> [--external-loads <grf.xml>] --out <id.sto>\n"
        "           [--cutoff 6 (Hz; negative: none)] [--time-range t0,t1] [--quiet]\n"
        "  rtmsk run <pipeline.toml>        the real-time pipeline: isolated, pinned processes over shared memory\n"
        "  rtmsk top [instance] [--once]    live view of a running pipeline (stage rates, ring fill, latency)\n"
        "  rtmsk view [instance] [--port 8080]  live web page: angle and moment plots, stick figure\n"
        "  rtmsk help");
}
}  // namespace

int main(int argc, char** argv) {
    if (argc < 2 || !std::strcmp(argv[1], "help") || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
        printUsage();
        return argc < 2 ? 2 : 0;
    }
    const std::string command = argv[1];
    try {
        if (command == "ik") return rtmsk::cli::runIk(argc - 2, argv + 2);
        if (command == "run") return rtmsk::cli::runPipelineCommand(argc - 2, argv + 2);
        if (command == "top") return rtmsk::cli::runTop(argc - 2, argv + 2);
        if (command == "view") return rtmsk::cli::runView(argc - 2, argv + 2);
        if (command == "__stage") return rtmsk::cli::runStageCommand(argc - 2, argv + 2);
        if (command == "id") return rtmsk::cli::runId(argc - 2, argv + 2);
        if (command == "demo") return rtmsk::cli::runDemo(argc - 2, argv + 2);
        std::fprintf(stderr, "rtmsk: unknown command '%s'\n\n", command.c_str());
        printUsage();
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "rtmsk %s: error: %s\n", command.c_str(), e.what());
        return 1;
    }
}
