# plugins/: the driver ABI and its C++ SDK (include/rtmsk/), the host side
# that loads a driver (host/), and the drivers, each a shared library
# exporting one C symbol.
add_library(rtmsk_driver_sdk INTERFACE)
target_include_directories(rtmsk_driver_sdk INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
add_library(rtmsk::driver_sdk ALIAS rtmsk_driver_sdk)
set_target_properties(rtmsk_driver_sdk PROPERTIES EXPORT_NAME driver_sdk)

# A device clock mapped to the host's: the host's and the drivers' that
# align several device clocks themselves (x-IMU3).
add_library(rtmsk_clock_alignment STATIC host/clock_alignment.cpp)
target_include_directories(rtmsk_clock_alignment PUBLIC ${CMAKE_SOURCE_DIR})
set_target_properties(rtmsk_clock_alignment PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(rtmsk_driver_host host/driver_host.cpp host/sample_check.cpp)
target_include_directories(rtmsk_driver_host PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(rtmsk_driver_host PUBLIC rtmsk_driver_sdk rtmsk_clock_alignment dl)

function(rtmsk_driver name)
  add_library(${name} MODULE ${ARGN})
  target_link_libraries(${name} PRIVATE rtmsk_driver_sdk)
  set_target_properties(${name} PROPERTIES PREFIX "" CXX_VISIBILITY_PRESET hidden
                        LIBRARY_OUTPUT_DIRECTORY ${RTMSK_PLUGIN_BUILD_DIR})
  install(TARGETS ${name} LIBRARY DESTINATION ${RTMSK_INSTALL_PLUGIN_DIR} COMPONENT runtime)
  set_property(GLOBAL APPEND PROPERTY RTMSK_DRIVERS ${name})
endfunction()

rtmsk_driver(rtmsk_driver_file_replay file_replay/file_replay.cpp)
target_link_libraries(rtmsk_driver_file_replay PRIVATE rtmsk_trial)
rtmsk_driver(rtmsk_driver_synthetic synthetic/synthetic.cpp)
target_link_libraries(rtmsk_driver_synthetic PRIVATE rtmsk_synthetic rtmsk_parsers)
rtmsk_driver(rtmsk_driver_orientation_replay orientation_replay/orientation_replay.cpp)
target_link_libraries(rtmsk_driver_orientation_replay PRIVATE rtmsk_io)
rtmsk_driver(rtmsk_driver_c3d_replay c3d_replay/c3d_replay.cpp)
target_link_libraries(rtmsk_driver_c3d_replay PRIVATE rtmsk_io)

install(DIRECTORY include/rtmsk DESTINATION include COMPONENT dev)
install(TARGETS rtmsk_driver_sdk EXPORT rtmsk-targets COMPONENT dev)

# Live drivers: sockets (net/), and each vendor's protocol as a static
# library the driver, the device simulator and the fuzz harness share.
add_library(rtmsk_net STATIC net/socket.cpp)
target_include_directories(rtmsk_net PUBLIC ${CMAKE_SOURCE_DIR})
set_target_properties(rtmsk_net PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(rtmsk_qtm_protocol STATIC qualisys/qtm_protocol.cpp)
target_include_directories(rtmsk_qtm_protocol PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(rtmsk_qtm_protocol PUBLIC rtmsk_net Eigen3::Eigen PRIVATE rtmsk_driver_sdk tinyxml2::tinyxml2)
set_target_properties(rtmsk_qtm_protocol PROPERTIES POSITION_INDEPENDENT_CODE ON)
rtmsk_driver(rtmsk_driver_qualisys qualisys/qtm_driver.cpp)
target_link_libraries(rtmsk_driver_qualisys PRIVATE rtmsk_qtm_protocol)
add_library(rtmsk_qtm_simulator STATIC qualisys/qtm_simulator.cpp)
target_link_libraries(rtmsk_qtm_simulator PUBLIC rtmsk_qtm_protocol rtmsk_io)

add_library(rtmsk_natnet_protocol STATIC natnet/natnet_protocol.cpp natnet/pcap_file.cpp)
target_include_directories(rtmsk_natnet_protocol PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(rtmsk_natnet_protocol PUBLIC rtmsk_net)
set_target_properties(rtmsk_natnet_protocol PROPERTIES POSITION_INDEPENDENT_CODE ON)
rtmsk_driver(rtmsk_driver_natnet natnet/natnet_driver.cpp)
target_link_libraries(rtmsk_driver_natnet PRIVATE rtmsk_natnet_protocol Eigen3::Eigen)
add_library(rtmsk_natnet_simulator STATIC natnet/natnet_simulator.cpp)
target_link_libraries(rtmsk_natnet_simulator PUBLIC rtmsk_natnet_protocol rtmsk_io)

# Wireless IMUs over UDP, one device per sensor: each protocol's codec, its
# driver on the shared UDP IMU driver (imu_udp/), and the simulated devices.
add_library(rtmsk_imu_protocols STATIC ximu3/ximu3_protocol.cpp ngimu/ngimu_protocol.cpp)
target_include_directories(rtmsk_imu_protocols PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(rtmsk_imu_protocols PUBLIC rtmsk_net)
set_target_properties(rtmsk_imu_protocols PROPERTIES POSITION_INDEPENDENT_CODE ON)
rtmsk_driver(rtmsk_driver_ximu3 ximu3/ximu3_driver.cpp)
target_link_libraries(rtmsk_driver_ximu3 PRIVATE rtmsk_imu_protocols rtmsk_clock_alignment Eigen3::Eigen)
rtmsk_driver(rtmsk_driver_ngimu ngimu/ngimu_driver.cpp)
target_link_libraries(rtmsk_driver_ngimu PRIVATE rtmsk_imu_protocols rtmsk_clock_alignment Eigen3::Eigen)
add_library(rtmsk_imu_simulator STATIC imu_udp/imu_simulator.cpp)
target_link_libraries(rtmsk_imu_simulator PUBLIC rtmsk_imu_protocols rtmsk_io)

# Drivers on a vendor's SDK that Debian does not package: each behind an
# option that is off by default, its SDK found by cmake/Find<SDK>.cmake.
if(RTMSK_WITH_VICON)
  find_package(ViconDataStreamSDK REQUIRED)
  add_subdirectory(vicon)
endif()
