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
rtmsk_test(test_id_opensim test_id_opensim.cpp)
rtmsk_test(test_id_identities test_id_identities.cpp)
rtmsk_test(test_filter_delay test_filter_delay.cpp)
rtmsk_test(test_demo test_demo.cpp)
target_compile_definitions(test_demo PRIVATE RTMSK_MODELS_DIR="${CMAKE_SOURCE_DIR}/models")

# shm/: multi-process tests (fork + exec of shm_peer) and a ThreadSanitizer build.
add_executable(shm_peer shm/shm_peer.cpp)
target_link_libraries(shm_peer PRIVATE rtmsk_shm)
rtmsk_test(test_shm shm/test_shm.cpp)
target_link_libraries(test_shm PRIVATE rtmsk_shm)
target_compile_definitions(test_shm PRIVATE SHM_PEER_PATH="$<TARGET_FILE:shm_peer>")
add_dependencies(test_shm shm_peer)

# The same channels between threads under ThreadSanitizer: shm/ is compiled
# again with -fsanitize=thread into this one binary.
add_executable(test_shm_tsan shm/test_shm_tsan.cpp ${CMAKE_SOURCE_DIR}/shm/segment.cpp)
target_include_directories(test_shm_tsan PRIVATE ${CMAKE_SOURCE_DIR})
# -Wno-tsan: TSan does not model the two seqlock fences; their correctness is
# checked by the multi-process torn-frame tests instead.
target_compile_options(test_shm_tsan PRIVATE -fsanitize=thread -O1 -g -Wno-tsan)
target_link_options(test_shm_tsan PRIVATE -fsanitize=thread)
target_link_libraries(test_shm_tsan PRIVATE rt pthread)
add_test(NAME test_shm_tsan COMMAND test_shm_tsan)
set_tests_properties(test_shm_tsan PROPERTIES TIMEOUT 600 ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1 exitcode=66")
