# libFuzzer harnesses with AddressSanitizer and UndefinedBehaviorSanitizer.
# Configured only with clang and -DRTMSK_FUZZ=ON (tests/fuzz/run.sh does it).
foreach(target TRC TABLE C3D OSIM SETUP TOML SAMPLE QTM NATNET XIMU3 NGIMU)
  string(TOLOWER ${target} name)
  add_executable(fuzz_${name} fuzz_targets.cpp)
  target_compile_definitions(fuzz_${name} PRIVATE FUZZ_${target})
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${name} PRIVATE rtmsk_tools rtmsk_pipeline rtmsk_driver_host rtmsk_qtm_protocol rtmsk_natnet_protocol rtmsk_imu_protocols)
endforeach()
