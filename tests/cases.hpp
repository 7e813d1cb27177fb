#pragma once
// The shared validation cases (letters as in ../shared/data/MANIFEST.md).
#include <string>

namespace rtmsk::test {

struct Case {
    const char* letter;
    const char* model;
    const char* setup;            // OpenSim IK setup
    const char* opensim46Ik;      // OpenSim 4.6 IK result
    const char* opensim46Markers; // OpenSim 4.6 model marker locations
};

inline const Case kCaseA{"A", "opensim-core/Applications/IK/tests/resources/subject01_simbody.osim",
                         "opensim-core/Applications/IK/tests/resources/subject01_Setup_InverseKinematics.xml",
                         "opensim46/caseA/subject01_walk1_ik.mot", "opensim46/caseA/subject01_ik_model_marker_locations.sto"};
inline const Case kCaseJ{"J", "opensim-models/Pipelines/Gait2392_Simbody/OutputReference/subject01_simbody.osim",
                         "opensim-models/Pipelines/Gait2392_Simbody/subject01_Setup_IK.xml",
                         "opensim46/caseJ/subject01_walk1_ik.mot", "opensim46/caseJ/subject01_ik_model_marker_locations.sto"};
inline const Case kCaseL{"L", "opensim-models_c71a184/Pipelines/Rajagopal/outputReference/subject01_registered.osim",
                         "opensim-models_c71a184/Pipelines/Rajagopal/Setup_IK.xml", "opensim46/caseL/subject01_run_ik.mot",
                         "opensim46/caseL/subject01_run_ik_model_marker_locations.sto"};

}  // namespace rtmsk::test
