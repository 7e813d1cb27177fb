# Every test binary finds the shared validation data through RTMSK_DATA
# (default: ../shared/data next to the project). A missing folder fails.
# CTest labels: unit (one component, no OpenSim reference), reference
# (against OpenSim's outputs, finite differences, identities), process (real
# binaries and processes), browser (headless Chromium).
function(rtmsk_test name label)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE rtmsk_tools rtmsk_synthetic rtmsk_reference GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE RTMSK_DEFAULT_DATA="${RTMSK_DEFAULT_DATA}" RTMSK_MODELS_DIR="${CMAKE_SOURCE_DIR}/models")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES TIMEOUT 600 LABELS ${label})
endfunction()
set(PLUGIN_DIR ${RTMSK_PLUGIN_BUILD_DIR})

rtmsk_test(test_function unit test_function.cpp)
rtmsk_test(test_io unit test_io.cpp)
rtmsk_test(test_c3d reference test_c3d.cpp)
rtmsk_test(test_kinematics reference test_kinematics.cpp)
rtmsk_test(test_ik_opensim reference test_ik_opensim.cpp)
rtmsk_test(test_ik_numerics reference test_ik_numerics.cpp)
rtmsk_test(test_bad_input unit test_bad_input.cpp)
# Replaces malloc and operator new to count them: not with a sanitizer's allocator.
if(NOT RTMSK_SANITIZE)
  rtmsk_test(test_no_alloc unit test_no_alloc.cpp)
  target_link_libraries(test_no_alloc PRIVATE rtmsk_driver_host rtmsk_qtm_simulator rtmsk_natnet_simulator rtmsk_imu_simulator)
  target_compile_definitions(test_no_alloc PRIVATE PLUGIN_DIR="${PLUGIN_DIR}")
  add_dependencies(test_no_alloc rtmsk_driver_qualisys rtmsk_driver_natnet rtmsk_driver_ximu3 rtmsk_driver_ngimu)
endif()
rtmsk_test(test_filters reference test_filters.cpp)
rtmsk_test(test_id_opensim reference test_id_opensim.cpp)
rtmsk_test(test_id_identities reference test_id_identities.cpp)
target_link_libraries(test_id_identities PRIVATE rtmsk_driver_sdk)
rtmsk_test(test_filter_delay reference test_filter_delay.cpp)
rtmsk_test(test_demo reference test_demo.cpp)

# shm/: multi-process tests (fork + exec of shm_peer) and a ThreadSanitizer build.
add_executable(shm_peer shm/shm_peer.cpp)
target_link_libraries(shm_peer PRIVATE rtmsk_shm)
rtmsk_test(test_shm unit shm/test_shm.cpp)
target_link_libraries(test_shm PRIVATE rtmsk_shm)
target_compile_definitions(test_shm PRIVATE SHM_PEER_PATH="$<TARGET_FILE:shm_peer>")
add_dependencies(test_shm shm_peer)

# The same channels between threads under ThreadSanitizer: shm/ is compiled
# again with -fsanitize=thread into this one binary (not in a build that
# already uses another sanitizer).
if(NOT RTMSK_SANITIZE)
add_executable(test_shm_tsan shm/test_shm_tsan.cpp ${CMAKE_SOURCE_DIR}/shm/segment.cpp)
target_include_directories(test_shm_tsan PRIVATE ${CMAKE_SOURCE_DIR})
# -Wno-tsan: TSan does not model the two seqlock fences; their correctness is
# checked by the multi-process torn-frame tests instead.
target_compile_options(test_shm_tsan PRIVATE -fsanitize=thread -O1 -g -Wno-tsan)
target_link_options(test_shm_tsan PRIVATE -fsanitize=thread)
target_link_libraries(test_shm_tsan PRIVATE rt pthread)
add_test(NAME test_shm_tsan COMMAND test_shm_tsan)
set_tests_properties(test_shm_tsan PROPERTIES TIMEOUT 600 LABELS unit ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1 exitcode=66")
endif()

# plugins/: the driver host against the real drivers and deliberately broken ones.
set(PLUGIN_TEST_DIR ${CMAKE_BINARY_DIR}/tests/plugins)
foreach(bad bad_abi missing_read too_many_markers)
  add_library(rtmsk_${bad}_driver MODULE plugins/bad_drivers.cpp)
  target_link_libraries(rtmsk_${bad}_driver PRIVATE rtmsk_driver_sdk)
  string(TOUPPER ${bad} macro)
  if(bad STREQUAL "bad_abi")
    set(macro BAD_ABI_MAJOR)
  endif()
  target_compile_definitions(rtmsk_${bad}_driver PRIVATE ${macro})
  set_target_properties(rtmsk_${bad}_driver PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${PLUGIN_TEST_DIR})
endforeach()
# LD_PRELOAD'ed into `rtmsk run` to count each process's allocations (not with a sanitizer's allocator).
if(NOT RTMSK_SANITIZE)
  add_library(rtmsk_alloc_probe MODULE alloc_probe.cpp)
  set_target_properties(rtmsk_alloc_probe PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${PLUGIN_TEST_DIR})
endif()
add_library(rtmsk_hostile_driver MODULE plugins/hostile_driver.cpp)
target_link_libraries(rtmsk_hostile_driver PRIVATE rtmsk_driver_sdk dl)
set_target_properties(rtmsk_hostile_driver PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${PLUGIN_TEST_DIR})
add_library(rtmsk_not_a_driver MODULE plugins/not_a_driver.cpp)
set_target_properties(rtmsk_not_a_driver PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${PLUGIN_TEST_DIR})
rtmsk_test(test_plugins unit test_plugins.cpp)
target_link_libraries(test_plugins PRIVATE rtmsk_driver_host)
target_compile_definitions(test_plugins PRIVATE PLUGIN_DIR="${PLUGIN_DIR}" PLUGIN_TEST_DIR="${PLUGIN_TEST_DIR}")
add_dependencies(test_plugins rtmsk_bad_abi_driver rtmsk_missing_read_driver rtmsk_not_a_driver
                 rtmsk_driver_file_replay rtmsk_driver_synthetic rtmsk_driver_c3d_replay)

# The pipeline as processes, driven through the rtmsk executable.
rtmsk_test(test_pipeline process test_pipeline.cpp)
target_compile_definitions(test_pipeline PRIVATE RTMSK_EXE="$<TARGET_FILE:rtmsk>" PLUGIN_DIR="${PLUGIN_DIR}"
                           PLUGIN_TEST_DIR="${PLUGIN_TEST_DIR}" RTMSK_MODELS_BUILD_DIR="${CMAKE_BINARY_DIR}/${RTMSK_INSTALL_MODELS_DIR}")
target_link_libraries(test_pipeline PRIVATE rtmsk_pipeline rtmsk_client)
add_dependencies(test_pipeline rtmsk rtmsk_driver_file_replay rtmsk_driver_synthetic rtmsk_bad_abi_driver rtmsk_too_many_markers_driver)
if(TARGET rtmsk_alloc_probe)
  target_compile_definitions(test_pipeline PRIVATE RTMSK_ALLOC_PROBE="$<TARGET_FILE:rtmsk_alloc_probe>")
  add_dependencies(test_pipeline rtmsk_alloc_probe)
endif()

rtmsk_test(test_pipeline_sizes process test_pipeline_sizes.cpp)
target_compile_definitions(test_pipeline_sizes PRIVATE RTMSK_EXE="$<TARGET_FILE:rtmsk>" PLUGIN_DIR="${PLUGIN_DIR}" PLUGIN_TEST_DIR="${PLUGIN_TEST_DIR}")
add_dependencies(test_pipeline_sizes rtmsk rtmsk_driver_file_replay rtmsk_driver_synthetic rtmsk_too_many_markers_driver)

rtmsk_test(test_reliability process test_reliability.cpp)
target_compile_definitions(test_reliability PRIVATE RTMSK_EXE="$<TARGET_FILE:rtmsk>" PLUGIN_DIR="${PLUGIN_DIR}" PLUGIN_TEST_DIR="${PLUGIN_TEST_DIR}")
target_link_libraries(test_reliability PRIVATE rtmsk_pipeline)
add_dependencies(test_reliability rtmsk rtmsk_driver_file_replay rtmsk_hostile_driver)

rtmsk_test(test_cli process test_cli.cpp)
target_compile_definitions(test_cli PRIVATE RTMSK_EXE="$<TARGET_FILE:rtmsk>" EXAMPLES_DIR="${CMAKE_BINARY_DIR}/examples")
add_dependencies(test_cli rtmsk kam_feedback c_reader)

# engine/client/: C++ and Python readers against a running pipeline.
if(RTMSK_BUILD_PYTHON)
rtmsk_test(test_client process test_client.cpp)
target_compile_definitions(test_client PRIVATE RTMSK_EXE="$<TARGET_FILE:rtmsk>" PLUGIN_DIR="${PLUGIN_DIR}"
                           PLUGIN_TEST_DIR="${PLUGIN_TEST_DIR}" PYTHON_EXE="${Python_EXECUTABLE}"
                           PYTHON_MODULE_DIR="$<TARGET_FILE_DIR:rtmsk_client_py>" TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(test_client PRIVATE rtmsk_client)
add_dependencies(test_client rtmsk rtmsk_driver_file_replay rtmsk_client_py)
endif()

# rtmsk view in headless Chromium; the screenshot stays in the build tree.
if(RTMSK_BUILD_VIEW)
rtmsk_test(test_view browser test_view.cpp)
target_compile_definitions(test_view PRIVATE RTMSK_EXE="$<TARGET_FILE:rtmsk>" SCREENSHOT_PATH="${CMAKE_CURRENT_BINARY_DIR}/view_screenshot.png"
                           PLUGIN_DIR="${PLUGIN_DIR}" SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(test_view rtmsk rtmsk_driver_synthetic rtmsk_driver_file_replay rtmsk_driver_c3d_replay)
endif()

# The install tree, a moved prefix, find_package(rtmsk) from outside, and the .deb.
add_test(NAME test_install COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_check.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(test_install PROPERTIES TIMEOUT 600 LABELS process)

# The vendor-SDK build path (Vicon): the find module against a fake SDK tree and none.
add_test(NAME test_vicon_find_module COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/vicon_find_module.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(test_vicon_find_module PROPERTIES TIMEOUT 120 LABELS unit)

# Live drivers against the vendors' own decoders and real captures.
set(RTMSK_NODE_MODULES_DIR ${CMAKE_BINARY_DIR}/vendor/node_modules)
rtmsk_test(test_live_qtm process test_live_qtm.cpp)
target_link_libraries(test_live_qtm PRIVATE rtmsk_driver_host rtmsk_qtm_simulator)
target_compile_definitions(test_live_qtm PRIVATE PLUGIN_DIR="${PLUGIN_DIR}" NODE_MODULES_DIR="${RTMSK_NODE_MODULES_DIR}" TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
add_dependencies(test_live_qtm rtmsk_driver_qualisys rtmsk_driver_c3d_replay)
rtmsk_test(test_live_natnet process test_live_natnet.cpp)
target_link_libraries(test_live_natnet PRIVATE rtmsk_driver_host rtmsk_natnet_simulator rtmsk_trial rtmsk_driver_sdk)
target_compile_definitions(test_live_natnet PRIVATE PLUGIN_DIR="${PLUGIN_DIR}" RTMSK_EXE="$<TARGET_FILE:rtmsk>")
add_dependencies(test_live_natnet rtmsk rtmsk_driver_natnet)
rtmsk_test(test_live_imus process test_live_imus.cpp)
# oscpack (Debian's liboscpack-dev): the reference the NGIMU's OSC codec is checked against, in the tests only.
find_library(OSCPACK_LIBRARY oscpack REQUIRED)
find_path(OSCPACK_INCLUDE_DIR osc/OscReceivedElements.h PATH_SUFFIXES oscpack REQUIRED)
target_link_libraries(test_live_imus PRIVATE rtmsk_driver_host rtmsk_imu_simulator ${OSCPACK_LIBRARY})
target_include_directories(test_live_imus PRIVATE ${OSCPACK_INCLUDE_DIR})
target_compile_definitions(test_live_imus PRIVATE PLUGIN_DIR="${PLUGIN_DIR}" RTMSK_EXE="$<TARGET_FILE:rtmsk>")
add_dependencies(test_live_imus rtmsk rtmsk_driver_ximu3 rtmsk_driver_ngimu)
# Alone: eight simulated devices stream in real time and the driver aligns
# their clocks from arrival times; with both of CI's cores busy with other
# tests, a starved sender delivered one sample late enough to be taken for
# its neighbour (0.04 rad at one frame, seen once), which says nothing of the
# IK the test compares.
set_tests_properties(test_live_imus PROPERTIES RUN_SERIAL TRUE)
rtmsk_test(test_live_pipeline process test_live_pipeline.cpp)
target_link_libraries(test_live_pipeline PRIVATE rtmsk_qtm_simulator rtmsk_natnet_simulator rtmsk_pipeline)
target_compile_definitions(test_live_pipeline PRIVATE PLUGIN_DIR="${PLUGIN_DIR}" RTMSK_EXE="$<TARGET_FILE:rtmsk>")
add_dependencies(test_live_pipeline rtmsk rtmsk_driver_qualisys rtmsk_driver_natnet rtmsk_driver_c3d_replay)
rtmsk_test(test_clock_alignment unit test_clock_alignment.cpp)
target_link_libraries(test_clock_alignment PRIVATE rtmsk_driver_host)
rtmsk_test(test_muscle_paths reference test_muscle_paths.cpp)
rtmsk_test(test_static_optimization reference test_static_optimization.cpp)
rtmsk_test(test_joint_reactions reference test_joint_reactions.cpp)
rtmsk_test(test_gap_fill reference test_gap_fill.cpp)
rtmsk_test(test_gait_kinetics reference test_gait_kinetics.cpp)
target_compile_definitions(test_static_optimization PRIVATE RTMSK_EXE="$<TARGET_FILE:rtmsk>")
add_dependencies(test_static_optimization rtmsk)
rtmsk_test(test_scale reference test_scale.cpp)
target_compile_definitions(test_scale PRIVATE RTMSK_EXE="$<TARGET_FILE:rtmsk>")
add_dependencies(test_scale rtmsk)
rtmsk_test(test_lab_trial reference test_lab_trial.cpp)
target_compile_definitions(test_lab_trial PRIVATE RTMSK_EXE="$<TARGET_FILE:rtmsk>")
add_dependencies(test_lab_trial rtmsk)

rtmsk_test(test_imu reference test_imu.cpp)
target_link_libraries(test_imu PRIVATE rtmsk_driver_host)
target_compile_definitions(test_imu PRIVATE RTMSK_EXE="$<TARGET_FILE:rtmsk>")
add_dependencies(test_imu rtmsk)

# The tree's own rules, checked as tests: no script of CI or the tests ends a
# pipe early under pipefail (tests/lint/check_scripts.sh says why).
add_test(NAME lint_scripts COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/lint/check_scripts.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(lint_scripts PROPERTIES TIMEOUT 60 LABELS unit)
# No #include runs against the layer order of doc/design/layers.md.
add_test(NAME lint_layers COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/lint/check_layers.py ${CMAKE_SOURCE_DIR})
set_tests_properties(lint_layers PROPERTIES TIMEOUT 60 LABELS unit)
# Every key of the pipeline file is in doc/config.md, and nothing else is.
add_test(NAME lint_config_doc COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/lint/check_config_doc.py ${CMAKE_SOURCE_DIR})
set_tests_properties(lint_config_doc PROPERTIES TIMEOUT 60 LABELS unit)
# Every command the README and doc/ quote runs (```sh blocks, in a scratch
# folder per page) or is checked (```sh lab-pc, ```sh bench): a documented
# command that fails fails the suite.
add_test(NAME doc_commands COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/doc/run_doc_commands.py ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}
                                   ${RTMSK_DEFAULT_DATA})
set_tests_properties(doc_commands PROPERTIES TIMEOUT 1800 LABELS process)
