#pragma once
// What the kernel says about this machine's CPUs, for placement decisions
// (rtmsk doctor, the stages' spin budgets).
#include <fstream>
#include <set>
#include <sstream>
#include <string>

namespace rtmsk {

inline std::string readFirstLine(const std::string& path) {
    std::ifstream in(path);
    std::string line;
    std::getline(in, line);
    return line;
}

// The kernel's CPU list format: "0-3,8,10-11" -> {0,1,2,3,8,10,11}.
inline std::set<int> parseCpuList(const std::string& list) {
    std::set<int> cpus;
    std::stringstream in(list);
    for (std::string item; std::getline(in, item, ',');) {
        if (item.empty()) continue;
        const auto dash = item.find('-');
        try {
            const int a = std::stoi(item.substr(0, dash)), b = dash == std::string::npos ? a : std::stoi(item.substr(dash + 1));
            for (int c = a; c <= b; ++c) cpus.insert(c);
        } catch (const std::exception&) {
        }
    }
    return cpus;
}

// The cores booted with isolcpus= (the scheduler puts nothing else there).
inline std::set<int> getIsolatedCpus() { return parseCpuList(readFirstLine("/sys/devices/system/cpu/isolated")); }

// The clock every time stamp reads, and whether it is a hypervisor's (then
// every latency measured includes the hypervisor's).
inline std::string getClocksource() { return readFirstLine("/sys/devices/system/clocksource/clocksource0/current_clocksource"); }
inline bool isVirtualMachineClock(const std::string& clocksource) {
    return clocksource == "kvm-clock" || clocksource == "hyperv_clocksource_tsc_page" || clocksource == "xen";
}

}  // namespace rtmsk
