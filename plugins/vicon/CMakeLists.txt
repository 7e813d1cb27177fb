# Only with -DRTMSK_WITH_VICON=ON (plugins/CMakeLists.txt): Vicon's SDK is not
# in Debian. What a lab needs is in README.md.
add_executable(rtmsk_vicon_sdk_check vicon_sdk_check.cpp)
target_link_libraries(rtmsk_vicon_sdk_check PRIVATE Vicon::DataStreamSDK)
set_target_properties(rtmsk_vicon_sdk_check PROPERTIES BUILD_RPATH ${CMAKE_BINARY_DIR}/bin RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
