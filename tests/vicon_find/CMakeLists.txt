# The Vicon find module on its own (tests/vicon_find_module.sh): a fake SDK
# tree must be found and give the imported target; no SDK must fail with the
# message that says what to install.
cmake_minimum_required(VERSION 3.25)
project(vicon_find_check LANGUAGES CXX)
list(APPEND CMAKE_MODULE_PATH ${RTMSK_SOURCE_DIR}/cmake)
find_package(ViconDataStreamSDK REQUIRED)
if(NOT TARGET Vicon::DataStreamSDK)
  message(FATAL_ERROR "found, but no Vicon::DataStreamSDK target")
endif()
get_target_property(location Vicon::DataStreamSDK IMPORTED_LOCATION)
message(STATUS "Vicon::DataStreamSDK -> ${location}")
