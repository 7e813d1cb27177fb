# The biomechanics core: model, kinematics, IK. It knows nothing of IPC.
add_library(rtmsk_core
  core/function.cpp
  core/model.cpp
  core/osim_loader.cpp
  core/kinematics.cpp
  core/ik.cpp
  core/table_io.cpp
  core/trc_io.cpp
  core/c3d_io.cpp
  core/ik_setup.cpp
  core/ik_trial.cpp
  core/simbody_system.cpp
  core/synthetic_gait.cpp
  core/natural_spline.cpp
  core/filters.cpp
  core/external_loads.cpp
  core/inverse_dynamics.cpp
  core/simbody_inverse_dynamics.cpp
  core/id_tool.cpp
)
target_include_directories(rtmsk_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rtmsk_core PUBLIC Eigen3::Eigen ${Simbody_LIBRARIES} tinyxml2::tinyxml2)
target_include_directories(rtmsk_core PUBLIC ${Simbody_INCLUDE_DIR})

# The pipeline's processes and the CLI: they wire the core to shm/ and plugins/.
add_library(rtmsk_pipeline pipeline/config.cpp pipeline/stages.cpp pipeline/supervisor.cpp)
target_include_directories(rtmsk_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rtmsk_pipeline PUBLIC rtmsk_core rtmsk_shm rtmsk_driver_host)

add_executable(rtmsk app/main.cpp app/cmd_ik.cpp app/cmd_demo.cpp app/cmd_id.cpp app/cmd_run.cpp app/cmd_top.cpp)
target_link_libraries(rtmsk PRIVATE rtmsk_pipeline)
target_compile_definitions(rtmsk PRIVATE RTMSK_MODELS_DIR="${CMAKE_SOURCE_DIR}/models" RTMSK_PLUGIN_DIR="${CMAKE_BINARY_DIR}/plugins")
add_dependencies(rtmsk rtmsk_driver_file_replay rtmsk_driver_synthetic rtmsk_driver_c3d_replay)
