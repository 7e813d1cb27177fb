#pragma once
// Case J as the engine benchmarks use it: the scaled gait2392 of OpenSim's
// pipeline, OpenSim 4.6's IK of its walk, prepared as the ID and analyze
// tools prepare coordinates (6 Hz), and the walk's two ground reactions.
#include <string>

#include "io/table_io.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "tools/id_tool.hpp"
#include "trial/external_loads.hpp"

namespace rtmsk::bench {

struct CaseJ {
    explicit CaseJ(const std::string& dataDir)
        : model(loadOsimModel(dataDir + "/opensim-models/Pipelines/Gait2392_Simbody/OutputReference/subject01_simbody.osim")),
          trajectories(prepareCoordinates(model, readTable(dataDir + "/opensim46/caseJ/subject01_walk1_ik.mot"), 6.0, "caseJ")),
          loadsSpec(readExternalLoads(dataDir + "/opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1_grf.xml")),
          loads(&model, loadsSpec, readTable(loadsSpec.dataFile)) {}
    CaseJ(const CaseJ&) = delete;  // loads points at model
    const Model model;
    const CoordinateTrajectories trajectories;
    const ExternalLoadsSpec loadsSpec;
    const ExternalLoads loads;
};

}  // namespace rtmsk::bench
