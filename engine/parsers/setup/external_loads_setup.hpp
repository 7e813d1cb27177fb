#pragma once
// OpenSim's ExternalLoads XML: the ExternalForce entries and the GRF file they name.
#include <string>
#include <vector>

namespace rtmsk {

struct ExternalForceSpec {
    std::string name;
    std::string appliedToBody;
    std::string forceExpressedInBody = "ground";
    std::string pointExpressedInBody = "ground";
    std::string forceIdentifier, pointIdentifier, torqueIdentifier;
    int line = 0;  // in the XML, for messages
};

struct ExternalLoadsSpec {
    std::string file;
    std::string dataFile;  // resolved against the XML's folder
    std::vector<ExternalForceSpec> forces;
};

ExternalLoadsSpec readExternalLoads(const std::string& path);
// OpenSim 4's layout; the datafile relative to the XML's folder when it is in it.
void writeExternalLoads(const std::string& path, const ExternalLoadsSpec& spec);

}  // namespace rtmsk
