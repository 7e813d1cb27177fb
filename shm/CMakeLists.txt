# shm/: transport only, no biomechanics. Headers plus one small source file.
add_library(rtmsk_shm segment.cpp)
target_include_directories(rtmsk_shm PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>)
target_link_libraries(rtmsk_shm PUBLIC rt)
set_target_properties(rtmsk_shm PROPERTIES EXPORT_NAME shm)
# Installed only as the client library's link dependency (its headers stay private).
install(TARGETS rtmsk_shm EXPORT rtmsk-targets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
