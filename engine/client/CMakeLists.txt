# Feedback clients: the read-only reader (C++ and C API), its Python module
# and examples. Public headers in include/rtmsk/; installed as rtmsk::client.
add_library(rtmsk_client reader.cpp c_api.cpp pipeline_info.cpp)
target_include_directories(rtmsk_client PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(rtmsk_client PRIVATE rtmsk_shm)
# The library is C++ inside: a pure-C consumer (project(x C)) links with the C
# driver, which knows nothing of the C++ runtime, so the library carries it.
target_link_libraries(rtmsk_client INTERFACE $<$<LINK_LANGUAGE:C>:stdc++> $<$<LINK_LANGUAGE:C>:m>)
set_target_properties(rtmsk_client PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME client)
add_library(rtmsk::client ALIAS rtmsk_client)

add_executable(kam_feedback examples/kam_feedback.cpp)
target_link_libraries(kam_feedback PRIVATE rtmsk_client)
add_executable(c_reader examples/c_reader.c)
target_link_libraries(c_reader PRIVATE rtmsk_client)
set_target_properties(kam_feedback c_reader PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/examples)

install(TARGETS rtmsk_client EXPORT rtmsk-targets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
install(DIRECTORY include/rtmsk DESTINATION include COMPONENT dev)
install(FILES examples/c_reader.c examples/kam_feedback.cpp examples/print_angles.py DESTINATION ${CMAKE_INSTALL_DATADIR}/rtmsk/examples COMPONENT dev)

if(RTMSK_BUILD_PYTHON)
  pybind11_add_module(rtmsk_client_py python/rtmsk_client_py.cpp)
  set_target_properties(rtmsk_client_py PROPERTIES OUTPUT_NAME rtmsk_client LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
  target_link_libraries(rtmsk_client_py PRIVATE rtmsk_client)
  install(TARGETS rtmsk_client_py LIBRARY DESTINATION ${RTMSK_INSTALL_PYTHON_DIR} COMPONENT runtime)
endif()
