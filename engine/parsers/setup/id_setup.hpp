#pragma once
// OpenSim's InverseDynamicsTool setup file, with paths resolved as OpenSim resolves them.
#include <optional>
#include <string>
#include <vector>

namespace rtmsk {

struct IdSetup {
    std::string setupFile, toolName, modelFile, coordinatesFile, externalLoadsFile, outputFile;
    std::optional<std::pair<double, double>> timeRange;
    double cutoffHz = -1;
    std::optional<bool> coordinatesInDegrees;  // the setup's flag, used when the file has none
    std::vector<std::string> forcesToExclude;   // force names or OpenSim's keywords (All, Muscles, Actuators)
};

IdSetup readIdSetup(const std::string& path);

}  // namespace rtmsk
