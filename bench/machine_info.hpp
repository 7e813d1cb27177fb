#pragma once
// Machine facts printed with every benchmark, so numbers can be compared.
#include <sched.h>
#include <sys/utsname.h>

#include <cerrno>
#include <cstring>

#include <cstdio>
#include <fstream>
#include <string>
#include <thread>

namespace rtmsk::bench {

inline std::string firstLineWith(const char* file, const char* key) {
    std::ifstream in(file);
    std::string line;
    while (std::getline(in, line))
        if (line.rfind(key, 0) == 0) return line.substr(line.find(':') + 2);
    return "unknown";
}

inline void printMachine() {
    utsname u{};
    uname(&u);
    std::ifstream cs("/sys/devices/system/clocksource/clocksource0/current_clocksource");
    std::string clocksource = "unknown";
    if (cs) std::getline(cs, clocksource);
    std::printf("machine: %s, %u logical cores, kernel %s %s, clocksource %s\n", firstLineWith("/proc/cpuinfo", "model name").c_str(),
                std::thread::hardware_concurrency(), u.sysname, u.release, clocksource.c_str());
}

// Pins the calling process to one CPU (or does nothing for cpu < 0) and says so.
inline void pinTo(int cpu) {
    if (cpu < 0) return;
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    std::printf("pinned to CPU %d: %s\n", cpu, sched_setaffinity(0, sizeof(set), &set) == 0 ? "ok" : std::strerror(errno));
}

}  // namespace rtmsk::bench
