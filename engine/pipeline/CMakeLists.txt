# The pipeline's stages (one per file in stages/), their registry, the
# runner and the supervisor: they wire the core to shm/ and plugins/.
add_library(rtmsk_pipeline config.cpp recording.cpp registry.cpp stage_support.cpp supervisor.cpp
            stages/acquisition.cpp stages/ik_worker.cpp stages/sequencer.cpp stages/filter.cpp stages/dynamics.cpp stages/muscles.cpp stages/recorder.cpp)
target_link_libraries(rtmsk_pipeline PUBLIC rtmsk_trial rtmsk_shm rtmsk_driver_host rtmsk_client tomlplusplus::tomlplusplus)
