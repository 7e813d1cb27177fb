# The rtmsk command line. It finds its plugins and models relative to its
# own location (../lib/rtmsk/plugins, ../share/rtmsk/models), in the build
# tree and installed alike.
set(VIEW_PAGE ${CMAKE_CURRENT_SOURCE_DIR}/view/page.html)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${VIEW_PAGE})
file(READ ${VIEW_PAGE} VIEW_PAGE_TEXT)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/view_page.cpp "extern const char* const kViewPage;\nconst char* const kViewPage = R\"rtmsk_page(${VIEW_PAGE_TEXT})rtmsk_page\";\n")
set(APP_SOURCES main.cpp commands.cpp install_paths.cpp cmd_ik.cpp cmd_demo.cpp cmd_id.cpp cmd_run.cpp cmd_top.cpp cmd_simulate.cpp cmd_probe.cpp cmd_convert.cpp cmd_scale.cpp cmd_so.cpp cmd_imu.cpp cmd_latency.cpp cmd_analyze.cpp cmd_doctor.cpp cmd_fill.cpp cmd_grf.cpp)
if(RTMSK_BUILD_VIEW)
  list(APPEND APP_SOURCES cmd_view.cpp ${CMAKE_CURRENT_BINARY_DIR}/view_page.cpp)
  # The 3D view's three.js: Debian's libjs-three, read where the package puts it (doc/deployment.md says why).
  set(RTMSK_THREE_DIR "/usr/share/javascript/three" CACHE PATH "where libjs-three installs three.js")
  set_source_files_properties(cmd_view.cpp PROPERTIES COMPILE_DEFINITIONS "kThreeDir=\"${RTMSK_THREE_DIR}\"")
endif()
# rtmsk --version: the version and the commit, refreshed at every build.
add_custom_target(rtmsk_version_header BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/rtmsk_version.hpp
                  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUT_DIR=${CMAKE_CURRENT_BINARY_DIR} -DVERSION=${PROJECT_VERSION}
                          -P ${CMAKE_SOURCE_DIR}/cmake/write_version.cmake
                  COMMENT "rtmsk version header" VERBATIM)
add_executable(rtmsk ${APP_SOURCES})
add_dependencies(rtmsk rtmsk_version_header)
target_include_directories(rtmsk PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(rtmsk PRIVATE rtmsk_pipeline rtmsk_tools rtmsk_synthetic rtmsk_client rtmsk_qtm_simulator rtmsk_natnet_simulator rtmsk_imu_simulator rtmsk_driver_host pthread)
target_compile_definitions(rtmsk PRIVATE RTMSK_PLUGIN_SUBDIR="${RTMSK_INSTALL_PLUGIN_DIR}" RTMSK_MODELS_SUBDIR="${RTMSK_INSTALL_MODELS_DIR}"
                           $<$<BOOL:${RTMSK_BUILD_VIEW}>:RTMSK_WITH_VIEW>)
set_target_properties(rtmsk PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
get_property(drivers GLOBAL PROPERTY RTMSK_DRIVERS)
add_dependencies(rtmsk ${drivers})
install(TARGETS rtmsk RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

# The man page rtmsk(1), from the command table (rtmsk __man), at build time.
set(RTMSK_MAN_PAGE ${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_MANDIR}/man1/rtmsk.1.gz)
add_custom_command(OUTPUT ${RTMSK_MAN_PAGE}
                   COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_MANDIR}/man1
                   COMMAND sh -c "\"$1\" __man | gzip -9n > \"$2\"" man $<TARGET_FILE:rtmsk> ${RTMSK_MAN_PAGE}
                   DEPENDS rtmsk COMMENT "man page rtmsk(1)" VERBATIM)
add_custom_target(rtmsk_man_page ALL DEPENDS ${RTMSK_MAN_PAGE})
install(FILES ${RTMSK_MAN_PAGE} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1 COMPONENT runtime)

# Deployment on a lab PC: the systemd unit and an example pipeline file.
install(FILES deploy/rtmsk@.service DESTINATION lib/systemd/system COMPONENT runtime)
install(FILES deploy/lab.toml.example DESTINATION ${CMAKE_INSTALL_DATADIR}/rtmsk/examples COMPONENT runtime)
