# Benchmarks: never run by CI; each is one documented command (see README).
add_executable(bench_ik bench_ik.cpp)
target_link_libraries(bench_ik PRIVATE rtmsk_core)
target_compile_definitions(bench_ik PRIVATE RTMSK_DEFAULT_DATA="${RTMSK_DEFAULT_DATA}")

add_executable(bench_id bench_id.cpp)
target_link_libraries(bench_id PRIVATE rtmsk_core)
target_compile_definitions(bench_id PRIVATE RTMSK_DEFAULT_DATA="${RTMSK_DEFAULT_DATA}")
