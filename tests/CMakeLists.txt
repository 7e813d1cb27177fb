# Every test binary finds the shared validation data through RTMSK_DATA
# (default: ../shared/data next to the project). A missing folder fails.
function(rtmsk_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE rtmsk_core GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE RTMSK_DEFAULT_DATA="${RTMSK_DEFAULT_DATA}")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES TIMEOUT 600)
endfunction()

rtmsk_test(test_function test_function.cpp)
rtmsk_test(test_io test_io.cpp)
rtmsk_test(test_kinematics test_kinematics.cpp)
rtmsk_test(test_ik_opensim test_ik_opensim.cpp)
rtmsk_test(test_bad_input test_bad_input.cpp)
rtmsk_test(test_no_alloc test_no_alloc.cpp)
rtmsk_test(test_filters test_filters.cpp)
rtmsk_test(test_demo test_demo.cpp)
target_compile_definitions(test_demo PRIVATE RTMSK_MODELS_DIR="${CMAKE_SOURCE_DIR}/models")
