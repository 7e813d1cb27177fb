#pragma once
// Machine facts printed with every benchmark, so numbers can be compared.
#include <sys/utsname.h>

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

}  // namespace rtmsk::bench
