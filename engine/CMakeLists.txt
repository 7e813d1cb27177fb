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

# The web view's page is embedded in the binary, so `rtmsk view` needs no files.
set(VIEW_PAGE ${CMAKE_CURRENT_SOURCE_DIR}/app/view/page.html)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${VIEW_PAGE})
file(READ ${VIEW_PAGE} VIEW_PAGE_TEXT)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/view_page.cpp "extern const char* const kViewPage;\nconst char* const kViewPage = R\"rtmsk_page(${VIEW_PAGE_TEXT})rtmsk_page\";\n")
add_executable(rtmsk app/main.cpp app/cmd_ik.cpp app/cmd_demo.cpp app/cmd_id.cpp app/cmd_run.cpp app/cmd_top.cpp app/cmd_view.cpp
               ${CMAKE_CURRENT_BINARY_DIR}/view_page.cpp)
target_link_libraries(rtmsk PRIVATE rtmsk_pipeline rtmsk_client pthread)
target_compile_definitions(rtmsk PRIVATE RTMSK_MODELS_DIR="${CMAKE_SOURCE_DIR}/models" RTMSK_PLUGIN_DIR="${CMAKE_BINARY_DIR}/plugins")
add_dependencies(rtmsk rtmsk_driver_file_replay rtmsk_driver_synthetic rtmsk_driver_c3d_replay)

# Feedback clients: the read-only reader (C++ and C API), its Python module and examples.
add_library(rtmsk_client client/reader.cpp client/c_api.cpp)
target_include_directories(rtmsk_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rtmsk_client PUBLIC rtmsk_shm)
add_executable(kam_feedback client/examples/kam_feedback.cpp)
target_link_libraries(kam_feedback PRIVATE rtmsk_client)
add_executable(c_reader client/examples/c_reader.c)
target_link_libraries(c_reader PRIVATE rtmsk_client)
set_target_properties(kam_feedback c_reader PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/examples)

pybind11_add_module(rtmsk_client_py client/python/rtmsk_client_py.cpp)
set_target_properties(rtmsk_client_py PROPERTIES OUTPUT_NAME rtmsk_client LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_link_libraries(rtmsk_client_py PRIVATE rtmsk_client)
