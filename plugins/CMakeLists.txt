# plugins/: the driver ABI (include/rtmsk_driver.h), the host side that loads
# a driver, and the drivers, each a shared library exporting one C symbol.
add_library(rtmsk_driver_host include/driver_host.hpp driver_host.cpp)
target_include_directories(rtmsk_driver_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rtmsk_driver_host PUBLIC dl)

function(rtmsk_driver name)
  add_library(${name} MODULE ${ARGN})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(${name} PRIVATE rtmsk_core)
  set_target_properties(${name} PROPERTIES PREFIX "" CXX_VISIBILITY_PRESET hidden
                        LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/plugins)
endfunction()

rtmsk_driver(rtmsk_driver_file_replay file_replay/file_replay.cpp)
rtmsk_driver(rtmsk_driver_synthetic synthetic/synthetic.cpp)
rtmsk_driver(rtmsk_driver_c3d_replay c3d_replay/c3d_replay.cpp)
