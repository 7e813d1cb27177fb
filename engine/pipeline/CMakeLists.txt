# The pipeline's processes, in phases: the configuration (parsed, then
# resolved), the run plan, the segments, the supervisor and its summary; the
# stage table (registry), the stage process runtime and the stages (one per
# file in stages/). They wire the core to shm/ and plugins/.
add_library(rtmsk_pipeline config.cpp config_resolution.cpp run_plan.cpp imu_calibration.cpp segments.cpp supervisor.cpp run_summary.cpp
            registry.cpp channels.cpp stage_support.cpp stage_runtime.cpp recording.cpp
            stages/acquisition.cpp stages/ik_worker.cpp stages/sequencer.cpp stages/filter.cpp stages/dynamics.cpp stages/muscles.cpp stages/joint_reactions.cpp stages/recorder.cpp)
target_link_libraries(rtmsk_pipeline PUBLIC rtmsk_trial rtmsk_shm rtmsk_driver_host rtmsk_client tomlplusplus::tomlplusplus)
