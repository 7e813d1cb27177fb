# shm/: transport only, no biomechanics. Headers plus one small source file.
add_library(rtmsk_shm segment.cpp)
target_include_directories(rtmsk_shm PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(rtmsk_shm PUBLIC rt)
