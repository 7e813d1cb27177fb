# Benchmarks: never run by CI; each is one documented command (see README).
add_executable(bench_ik bench_ik.cpp)
target_link_libraries(bench_ik PRIVATE rtmsk_tools rtmsk_reference)
target_compile_definitions(bench_ik PRIVATE RTMSK_DEFAULT_DATA="${RTMSK_DEFAULT_DATA}")

add_executable(bench_id bench_id.cpp)
target_link_libraries(bench_id PRIVATE rtmsk_tools rtmsk_reference)
target_compile_definitions(bench_id PRIVATE RTMSK_DEFAULT_DATA="${RTMSK_DEFAULT_DATA}")

add_executable(bench_shm bench_shm.cpp)
target_link_libraries(bench_shm PRIVATE rtmsk_shm pthread)
target_include_directories(bench_shm PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

add_executable(bench_pipeline bench_pipeline.cpp)
target_compile_definitions(bench_pipeline PRIVATE RTMSK_DEFAULT_DATA="${RTMSK_DEFAULT_DATA}" RTMSK_EXE="$<TARGET_FILE:rtmsk>"
                           RTMSK_PLUGIN_DIR="${RTMSK_PLUGIN_BUILD_DIR}")
add_dependencies(bench_pipeline rtmsk)

add_executable(bench_live bench_live.cpp)
target_link_libraries(bench_live PRIVATE rtmsk_qtm_simulator rtmsk_natnet_protocol)
target_compile_definitions(bench_live PRIVATE RTMSK_DEFAULT_DATA="${RTMSK_DEFAULT_DATA}" RTMSK_EXE="$<TARGET_FILE:rtmsk>"
                           RTMSK_PLUGIN_DIR="${RTMSK_PLUGIN_BUILD_DIR}")
add_dependencies(bench_live rtmsk rtmsk_driver_qualisys rtmsk_driver_natnet)

add_executable(bench_muscles bench_muscles.cpp)
target_link_libraries(bench_muscles PRIVATE rtmsk_tools)
target_compile_definitions(bench_muscles PRIVATE RTMSK_DEFAULT_DATA="${RTMSK_DEFAULT_DATA}")

add_executable(bench_so bench_so.cpp)
target_link_libraries(bench_so PRIVATE rtmsk_tools rtmsk_reference)
target_compile_definitions(bench_so PRIVATE RTMSK_DEFAULT_DATA="${RTMSK_DEFAULT_DATA}")

add_executable(bench_imu bench_imu.cpp)
target_link_libraries(bench_imu PRIVATE rtmsk_tools rtmsk_reference)
target_compile_definitions(bench_imu PRIVATE RTMSK_DEFAULT_DATA="${RTMSK_DEFAULT_DATA}")
