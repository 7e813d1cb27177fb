#pragma once
// Device marker names to model marker names: a driver's `markers_file`
// option. One pair per line, "device_name model_name", '#' starts a comment.
// Names the file does not mention stay as the device spells them.
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace rtmsk::plugins {

inline std::map<std::string, std::string> readMarkerNameMap(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error("markers_file " + path + ": cannot be opened");
    std::map<std::string, std::string> map;
    std::string line;
    for (int number = 1; std::getline(in, line); ++number) {
        if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
        std::istringstream words(line);
        std::string from, to, extra;
        if (!(words >> from)) continue;
        if (!(words >> to) || (words >> extra))
            throw std::runtime_error("markers_file " + path + " line " + std::to_string(number) + ": expected 'device_name model_name'");
        if (!map.emplace(from, to).second)
            throw std::runtime_error("markers_file " + path + " line " + std::to_string(number) + ": '" + from + "' is mapped twice");
    }
    return map;
}

inline std::vector<std::string> applyMarkerNameMap(const std::vector<std::string>& names, const std::map<std::string, std::string>& map) {
    std::vector<std::string> out;
    for (const auto& n : names) {
        const auto it = map.find(n);
        out.push_back(it == map.end() ? n : it->second);
    }
    return out;
}

}  // namespace rtmsk::plugins
