#pragma once
// Case J as the engine benchmarks use it: the scaled gait2392 of OpenSim's
// pipeline, OpenSim 4.6's IK of its walk, prepared as the ID and analyze
// tools prepare coordinates (6 Hz).
#include <string>

#include "io/table_io.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "tools/id_tool.hpp"

namespace rtmsk::bench {

struct CaseJ {
    Model model;
    CoordinateTrajectories trajectories;
};

inline CaseJ loadCaseJ(const std::string& dataDir) {
    CaseJ c{loadOsimModel(dataDir + "/opensim-models/Pipelines/Gait2392_Simbody/OutputReference/subject01_simbody.osim"), {}};
    const Table ik = readTable(dataDir + "/opensim46/caseJ/subject01_walk1_ik.mot");
    c.trajectories = prepareCoordinates(c.model, ik, 6.0, "caseJ");
    return c;
}

}  // namespace rtmsk::bench
