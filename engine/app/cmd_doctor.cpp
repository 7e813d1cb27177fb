// rtmsk doctor [pipeline.toml]: is this PC ready for real-time work, and is
// the pipeline file's placement sound on it? Every finding says what to do.
// A blocking problem (the run would fail or spin stages would starve each
// other) makes the exit status 1; warnings cost latency but run.
#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>
#include <dirent.h>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "common/cpus.hpp"
#include "common/error.hpp"
#include "pipeline/config_resolution.hpp"
#include "pipeline/registry.hpp"

namespace rtmsk::cli {

namespace {

std::string kernelParameter(const std::string& cmdline, const std::string& key) {
    std::stringstream in(cmdline);
    for (std::string word; in >> word;)
        if (word.rfind(key + "=", 0) == 0) return word.substr(key.size() + 1);
    return {};
}

bool isProcessRunning(const std::string& comm) {
    DIR* d = opendir("/proc");
    if (!d) return false;
    bool found = false;
    while (dirent* e = readdir(d))
        if (e->d_name[0] >= '0' && e->d_name[0] <= '9' && readFirstLine(std::string("/proc/") + e->d_name + "/comm") == comm) found = true;
    closedir(d);
    return found;
}

// The effective capability bit, from /proc/self/status (no libcap needed).
bool hasCapability(int bit) {
    std::ifstream in("/proc/self/status");
    for (std::string line; std::getline(in, line);)
        if (line.rfind("CapEff:", 0) == 0) return (std::stoull(line.substr(7), nullptr, 16) >> bit) & 1;
    return false;
}
constexpr int kCapIpcLock = 14, kCapSysNice = 23;

struct Report {
    int blocking = 0, warnings = 0;
    void ok(const std::string& what) { std::printf("  ok    %s\n", what.c_str()); }
    void warn(const std::string& what, const std::string& remedy) {
        ++warnings;
        std::printf("  warn  %s\n        -> %s\n", what.c_str(), remedy.c_str());
    }
    void fail(const std::string& what, const std::string& remedy) {
        ++blocking;
        std::printf("  FAIL  %s\n        -> %s\n", what.c_str(), remedy.c_str());
    }
};

std::string join(const std::set<int>& cpus) {
    std::string s;
    for (int c : cpus) s += (s.empty() ? "" : ",") + std::to_string(c);
    return s.empty() ? "none" : s;
}

// The pipeline file, read so that every problem it has is a finding of its
// own (a run stops at the first reading, listing them all; here they sit
// beside the PC's). What could be read is still checked for placement.
std::optional<pipeline::PipelineConfig> readConfigFindings(const std::string& path, Report& r) {
    std::printf("pipeline file %s\n", path.c_str());
    std::vector<std::string> findings;
    std::optional<pipeline::PipelineConfig> config;
    try {
        config = pipeline::readPipelineConfig(path, &findings);
        pipeline::resolvePipelineConfig(*config, getPluginDir());
    } catch (const Error& e) {
        findings.push_back(e.what());
        if (config && !config->resolved) config.reset();  // placement needs the resolved layout
    }
    for (const std::string& f : findings) r.fail(f, "fix it in " + path + " (doc/config.md lists every key)");
    if (findings.empty()) r.ok("every key is known and valid");
    std::printf("\n");
    return config;
}

// How a kernel parameter gets set: Debian boots through GRUB.
constexpr const char* kHowToSetKernelParameters =
    "\n           (append to GRUB_CMDLINE_LINUX in /etc/default/grub, run 'sudo update-grub', reboot;"
    "\n            'cat /proc/cmdline' then shows them)";

}  // namespace

int runDoctor(const Flags& flags) {
    Report r;
    const int cores = static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN));
    const std::string cmdline = readFirstLine("/proc/cmdline");
    const std::set<int> isolated = getIsolatedCpus();
    std::string relevant;
    for (const char* key : {"isolcpus", "nohz_full", "rcu_nocbs", "clocksource", "tsc", "mitigations"})
        if (const std::string v = kernelParameter(cmdline, key); !v.empty()) relevant += std::string(" ") + key + "=" + v;
    std::printf("rtmsk doctor: %d CPUs; kernel parameters that matter here:%s\n\n", cores, relevant.empty() ? " none" : relevant.c_str());
    std::optional<pipeline::PipelineConfig> config;
    if (!flags.operands.empty()) config = readConfigFindings(flags.operands[0], r);
    std::printf("cores\n");
    if (isolated.empty())
        r.warn("no isolated cores",
               std::string("for a lab PC, boot with isolcpus=<cores> nohz_full=<cores> rcu_nocbs=<cores> (say 2-5 of 0-7) and pin the latency path there") +
                   kHowToSetKernelParameters);
    else
        r.ok("isolated cores " + join(isolated));
    for (const char* key : {"nohz_full", "rcu_nocbs"})
        if (!isolated.empty() && kernelParameter(cmdline, key).empty())
            r.warn(std::string(key) + " is not set", std::string("add ") + key + "=" + join(isolated) + " so the isolated cores take no timer ticks or RCU callbacks" + kHowToSetKernelParameters);

    std::printf("\nfrequency\n");
    std::map<std::string, std::set<int>> governors;
    for (int c = 0; c < cores; ++c) {
        const std::string g = readFirstLine("/sys/devices/system/cpu/cpu" + std::to_string(c) + "/cpufreq/scaling_governor");
        if (!g.empty()) governors[g].insert(c);
    }
    if (governors.empty()) r.ok("no cpufreq control visible (a VM, or fixed frequency)");
    for (const auto& [g, cpus] : governors)
        if (g == "performance") r.ok("governor performance on CPUs " + join(cpus));
        else r.warn("governor " + g + " on CPUs " + join(cpus), "cpupower frequency-set -g performance (frequency ramps add tens of µs after idle)");
    if (readFirstLine("/sys/devices/system/cpu/cpufreq/boost") == "1" || readFirstLine("/sys/devices/system/cpu/intel_pstate/no_turbo") == "0")
        r.warn("turbo boost is on", "for steady timings turn it off (echo 0 > /sys/devices/system/cpu/cpufreq/boost, or intel_pstate/no_turbo = 1)");

    std::printf("\nprivileges\n");
    rlimit rt{}, lock{};
    getrlimit(RLIMIT_RTPRIO, &rt);
    getrlimit(RLIMIT_MEMLOCK, &lock);
    const bool sysNice = hasCapability(kCapSysNice), ipcLock = hasCapability(kCapIpcLock);
    const int wantedPriority = config ? config->realtime.fifoPriority : 0;
    const auto rtLimit = rt.rlim_cur == RLIM_INFINITY ? 99 : static_cast<long>(rt.rlim_cur);
    if (sysNice || rtLimit >= 1)
        r.ok(std::string("SCHED_FIFO allowed") + (sysNice ? " (CAP_SYS_NICE)" : " up to priority " + std::to_string(rtLimit)));
    if (wantedPriority > 0 && !sysNice && rtLimit < wantedPriority)
        r.fail("realtime.fifo_priority = " + std::to_string(wantedPriority) + " but RLIMIT_RTPRIO is " + std::to_string(rtLimit),
               "add '<user> - rtprio 99' to /etc/security/limits.d/rtmsk.conf (or LimitRTPRIO=99 in the systemd unit), or lower the priority");
    else if (!sysNice && rtLimit < 1)
        r.warn("SCHED_FIFO not allowed (RLIMIT_RTPRIO 0, no CAP_SYS_NICE)", "add '<user> - rtprio 99' to /etc/security/limits.d/rtmsk.conf");
    const bool lockUnlimited = lock.rlim_cur == RLIM_INFINITY || ipcLock;
    if (config && config->realtime.lockMemory && !lockUnlimited)
        r.fail("realtime.lock_memory = true but RLIMIT_MEMLOCK is " + std::to_string(lock.rlim_cur / 1024) + " KiB",
               "add '<user> - memlock unlimited' to /etc/security/limits.d/rtmsk.conf (or LimitMEMLOCK=infinity in the unit)");
    else if (lockUnlimited) r.ok("memory locking unlimited");
    else r.warn("RLIMIT_MEMLOCK is " + std::to_string(lock.rlim_cur / 1024) + " KiB", "raise it to lock the pipeline's memory (page faults cost ms)");

    std::printf("\nmemory and clocks\n");
    const std::string thp = readFirstLine("/sys/kernel/mm/transparent_hugepage/enabled");
    if (thp.find("[always]") != std::string::npos)
        r.warn("transparent huge pages: always", "echo madvise > /sys/kernel/mm/transparent_hugepage/enabled (compaction stalls a running stage)");
    else r.ok("transparent huge pages: " + thp);
    std::ifstream swaps("/proc/swaps");
    std::string line;
    int swapDevices = -1;
    while (std::getline(swaps, line)) ++swapDevices;
    if (swapDevices > 0) r.warn("swap is on", "swapoff -a on a dedicated lab PC, or set realtime.lock_memory = true");
    else r.ok("no swap");
    const std::string clock = getClocksource();
    if (clock == "tsc") r.ok("clocksource tsc");
    else if (isVirtualMachineClock(clock)) r.warn("clocksource " + clock + " (a virtual machine)", "latency on a VM includes the hypervisor's: measure on the lab PC itself");
    else r.warn("clocksource " + clock,
                std::string("boot with clocksource=tsc tsc=reliable if the CPU's TSC is invariant (every time stamp reads the clock)") + kHowToSetKernelParameters);
    if (isProcessRunning("irqbalance") && !isolated.empty())
        r.warn("irqbalance runs and may move interrupts onto the isolated cores", "set IRQBALANCE_BANNED_CPULIST=" + join(isolated) + " in /etc/default/irqbalance");

    if (config) {
        std::printf("\nplacement in %s\n", config->file.c_str());
        // Per process (a chain of stages shares one: layout.processes), not per stage.
        std::map<int, std::vector<std::string>> onCpu;
        for (const pipeline::ProcessSpec& p : pipeline::getProcessLayout(*config))
            for (int i = 0; i < pipeline::countInstances(p.getHead(), *config); ++i)
                if (const int c = p.getCpu(*config, i); c >= 0)
                    onCpu[c].push_back(p.getName() + (p.getHead().perWorker ? " " + std::to_string(i) : std::string()));
        if (onCpu.empty()) r.warn("no [cpus] pinning", "pin acquisition, the IK workers, sequencer, filter and dynamics to isolated cores; the recorder and readers elsewhere");
        for (const auto& [cpu, roles] : onCpu) {
            std::string names;
            for (const auto& n : roles) names += (names.empty() ? "" : ", ") + n;
            if (config->realtime.busySpin && roles.size() > 1)
                r.fail("CPU " + std::to_string(cpu) + " runs " + names + " with realtime.wait = \"spin\"",
                       "spinning stages never yield: give each its own core, or use wait = \"sleep\"");
            if (!isolated.empty() && !isolated.count(cpu) && roles.front() != "recorder")
                r.warn("CPU " + std::to_string(cpu) + " (" + names + ") is not isolated: it shares with housekeeping and interrupts",
                       "move it onto an isolated core");
            const std::set<int> siblings = parseCpuList(readFirstLine("/sys/devices/system/cpu/cpu" + std::to_string(cpu) + "/topology/thread_siblings_list"));
            for (int s : siblings)
                if (s != cpu && onCpu.count(s))
                    r.warn("CPUs " + std::to_string(cpu) + " and " + std::to_string(s) + " are SMT siblings of one core, both pinned",
                           "use one thread per physical core on the latency path (or disable SMT)");
        }
        if (isolated.count(0)) r.warn("CPU 0 is isolated", "leave CPU 0 to housekeeping");
    }
    std::printf("\n%d blocking problem(s), %d warning(s)\n", r.blocking, r.warnings);
    return r.blocking ? 1 : 0;
}

}  // namespace rtmsk::cli
