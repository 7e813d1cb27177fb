#pragma once
// Running `rtmsk run` from a test: a temporary folder, the case J (gait2392)
// replay configuration, and the supervisor as a child process.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <sstream>
#include <string>

#include "cases.hpp"
#include "test_support.hpp"

namespace rtmsk::test {

inline const std::string kGait = "opensim-models/Pipelines/Gait2392_Simbody/";

inline std::string tempDir(const std::string& name) {
    const std::filesystem::path d = std::filesystem::temp_directory_path() / ("rtmsk_pipeline_" + std::to_string(getpid()) + "_" + name);
    std::filesystem::remove_all(d);
    std::filesystem::create_directories(d);
    return d.string();
}

// The IK task set of an IK setup (default: Gait2392's), as a file of its own.
inline std::string writeTasks(const std::string& dir, const std::string& setup = data(kGait + "subject01_Setup_IK.xml")) {
    const std::string s = readText(setup);
    const auto a = s.find("<IKTaskSet"), b = s.find("</IKTaskSet>") + 12;
    const std::string path = dir + "/tasks.xml";
    std::ofstream(path) << "<?xml version=\"1.0\"?>\n<OpenSimDocument Version=\"30000\">\n" << s.substr(a, b - a) << "\n</OpenSimDocument>\n";
    return path;
}

inline std::string writeConfig(const std::string& dir, const std::string& instance, int workers, const std::string& speed,
                        const std::string& extra = "", const std::string& trc = "subject01_walk1.trc", int capacity = 1024,
                        const std::string& plugin = PLUGIN_DIR "/rtmsk_driver_file_replay.so", const std::string& driverOptions = "") {
    const std::string path = dir + "/pipeline.toml";
    std::ofstream f(path);
    f << "instance = \"" << instance << "\"\n[model]\nfile = \"" << data(kCaseJ.model) << "\"\n[ik]\nworkers = " << workers
      << "\ntasks = \"" << writeTasks(dir) << "\"\naccuracy = 1e-5\n[driver]\nplugin = \"" << plugin << "\"\n[driver.options]\ntrc = \""
      << data(kGait + trc) << "\"\nexternal_loads = \"" << data(kGait + "subject01_walk1_grf.xml") << "\"\nspeed = \"" << speed
      << "\"\n" << driverOptions << "[loads]\nbodies = [\"calcn_r\", \"calcn_l\"]\n[filter]\ncutoff_hz = 6\n[channels]\ncapacity = " << capacity
      << "\n[output]\ndirectory = \"" << dir << "/out\"\n"
      << extra;
    return path;
}

struct RunResult {
    int exitCode;
    std::string output;
};

// during(pid): runs while the supervisor (pid) runs.
inline RunResult runPipeline(const std::string& config, const std::function<void(pid_t)>& during) {
    const std::string log = config + ".log";
    const pid_t pid = fork();
    if (pid == 0) {
        freopen(log.c_str(), "w", stdout);
        dup2(fileno(stdout), fileno(stderr));
        execl(RTMSK_EXE, "rtmsk", "run", config.c_str(), static_cast<char*>(nullptr));
        _exit(127);
    }
    if (during) during(pid);
    int status = 0;
    waitpid(pid, &status, 0);
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, readText(log)};
}
inline RunResult runPipeline(const std::string& config, const std::function<void()>& during = {}) {
    return runPipeline(config, [&](pid_t) {
        if (during) during();
    });
}

// The summary's frame accounting: every acquired frame in exactly one category.
struct FrameAccount {
    std::uint64_t acquired = ~0ull, refused = ~0ull, dropped = ~0ull, lost = ~0ull, recorded = ~0ull, lapped = ~0ull, inFlight = ~0ull;
    std::uint64_t takenFromWorkers = ~0ull, restarts = ~0ull;
    bool balances() const { return acquired == refused + dropped + lost + recorded + lapped + inFlight; }
};

inline std::uint64_t findCount(const std::string& out, const std::string& what) {
    std::smatch m;
    if (!std::regex_search(out, m, std::regex(what + " (\\d+)"))) return ~0ull;
    return std::stoull(m[1]);
}

inline FrameAccount readAccount(const std::string& out) {
    FrameAccount a;
    a.acquired = findCount(out, "frames acquired");
    a.refused = findCount(out, "refused \\(bad driver output\\)");
    a.dropped = findCount(out, "dropped at acquisition \\(IK behind\\)");
    a.lost = findCount(out, "lost in the pipeline");
    a.recorded = findCount(out, "\\+ recorded");
    a.lapped = findCount(out, "recorder lapped");
    a.inFlight = findCount(out, "in flight when a stage failed");
    if (a.inFlight == ~0ull) a.inFlight = findCount(out, "not written \\(the recorder failed\\)");
    a.takenFromWorkers = findCount(out, "taken from a crashed or frozen IK worker");
    a.restarts = findCount(out, "stage restarts");
    return a;
}

// Rows of an OpenSim table as its header announces them, and as it holds them.
inline std::pair<long, long> countRows(const std::string& path) {
    std::ifstream in(path);
    std::string line;
    long announced = -1, rows = -1;
    bool body = false;
    while (std::getline(in, line)) {
        if (!body && line.rfind("nRows=", 0) == 0) announced = std::stol(line.substr(6));
        if (body) ++rows;
        if (line == "endheader") body = true;
    }
    return {announced, rows};
}

}  // namespace rtmsk::test
