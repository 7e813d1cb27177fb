# Benchmarks: never run by CI; each is one documented command (doc/benchmarks.md).
# Every benchmark finds the shared data as the tests do (RTMSK_DATA, else the configured default).
function(rtmsk_add_benchmark name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE RTMSK_DEFAULT_DATA="${RTMSK_DEFAULT_DATA}" RTMSK_EXE="$<TARGET_FILE:rtmsk>"
                             RTMSK_PLUGIN_DIR="${RTMSK_PLUGIN_BUILD_DIR}")
endfunction()

rtmsk_add_benchmark(bench_ik rtmsk_tools rtmsk_reference)
rtmsk_add_benchmark(bench_id rtmsk_tools rtmsk_reference)
rtmsk_add_benchmark(bench_so rtmsk_tools rtmsk_reference)
rtmsk_add_benchmark(bench_imu rtmsk_tools rtmsk_reference)
rtmsk_add_benchmark(bench_muscles rtmsk_tools)
rtmsk_add_benchmark(bench_shm rtmsk_shm pthread)
# These two run the rtmsk binary and its driver plugins.
rtmsk_add_benchmark(bench_pipeline)
add_dependencies(bench_pipeline rtmsk)
rtmsk_add_benchmark(bench_live rtmsk_qtm_simulator rtmsk_natnet_protocol)
add_dependencies(bench_live rtmsk rtmsk_driver_qualisys rtmsk_driver_natnet)
