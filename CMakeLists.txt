cmake_minimum_required(VERSION 3.25)
project(rtmsk VERSION 0.2.0 LANGUAGES C CXX)

option(RTMSK_BUILD_TESTS "Build the test suite" ON)
option(RTMSK_FUZZ "Build the libFuzzer harnesses (clang; tests/fuzz/run.sh)" OFF)
option(RTMSK_BUILD_BENCH "Build the benchmarks" ON)
option(RTMSK_BUILD_PYTHON "Build the Python client module" ON)
option(RTMSK_BUILD_VIEW "Build rtmsk view (Boost.Beast web page)" ON)
option(RTMSK_WITH_VICON "Build against Vicon's DataStream SDK (not in Debian; plugins/vicon/README.md)" OFF)
set(RTMSK_SANITIZE "" CACHE STRING "Sanitizers for the whole build: '', 'address,undefined'")

# C++17: Simbody 3.7 headers are ambiguous under C++20 comparison rules.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Engine libraries link into driver plugins (shared objects), so everything is PIC.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# Release defines NDEBUG, so no third-party assert (toml++'s among them) can
# abort a lab's run. Only rtmsk_reference, which includes Simbody's headers,
# undefines it (engine/CMakeLists.txt says why); the rtmsk binary and the
# drivers never include them.
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
add_compile_definitions(EIGEN_NO_DEBUG)
if(RTMSK_SANITIZE)
  add_compile_options(-fsanitize=${RTMSK_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${RTMSK_SANITIZE})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
set(RTMSK_INSTALL_PLUGIN_DIR ${CMAKE_INSTALL_LIBDIR}/rtmsk/plugins)
set(RTMSK_INSTALL_MODELS_DIR ${CMAKE_INSTALL_DATADIR}/rtmsk/models)
set(RTMSK_INSTALL_PYTHON_DIR lib/python3/dist-packages)
# The build tree mirrors the install layout, so the binary finds its
# plugins and models the same way in both.
set(RTMSK_PLUGIN_BUILD_DIR ${CMAKE_BINARY_DIR}/${RTMSK_INSTALL_PLUGIN_DIR})
file(COPY ${CMAKE_SOURCE_DIR}/models/ DESTINATION ${CMAKE_BINARY_DIR}/${RTMSK_INSTALL_MODELS_DIR})
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/models/rtmsk_demo.osim)

# Every dependency is a Debian 12 package, installed by .ci/setup.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Simbody 3.7 REQUIRED)
find_package(tinyxml2 REQUIRED)
find_package(tomlplusplus 3 REQUIRED)
if(RTMSK_BUILD_VIEW)
  find_package(Boost 1.74 REQUIRED)
endif()
if(RTMSK_BUILD_PYTHON)
  # Debian's python3 (not a user's pyenv) is the one python3-pybind11 and numpy serve.
  if(EXISTS /usr/bin/python3 AND NOT Python_EXECUTABLE)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG REQUIRED)
endif()

# Where tests and benchmarks find ../shared/data (overridable with RTMSK_DATA).
get_filename_component(RTMSK_DEFAULT_DATA "${CMAKE_SOURCE_DIR}/../shared/data" ABSOLUTE)

add_subdirectory(shm)
add_subdirectory(plugins)
add_subdirectory(engine)
if(RTMSK_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(RTMSK_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RTMSK_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# Install: the CLI, plugins, demo model, Python module, headers, and a CMake
# package so a lab's program finds the client with find_package(rtmsk).
install(DIRECTORY models/ DESTINATION ${RTMSK_INSTALL_MODELS_DIR} COMPONENT runtime)
include(CMakePackageConfigHelpers)
install(EXPORT rtmsk-targets NAMESPACE rtmsk:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/rtmsk COMPONENT dev)
configure_package_config_file(cmake/rtmsk-config.cmake.in ${CMAKE_BINARY_DIR}/rtmsk-config.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/rtmsk)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/rtmsk-config-version.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/rtmsk-config.cmake ${CMAKE_BINARY_DIR}/rtmsk-config-version.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/rtmsk COMPONENT dev)

# The documentation beside the binary: the README and doc/ (the systemd unit
# and the man page point there).
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)
install(DIRECTORY doc/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/doc COMPONENT runtime)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME rtmsk)
set(CPACK_PACKAGE_CONTACT "rtmsk developers")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Real-time musculoskeletal engine: IK, ID over shared memory, pinned processes")
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# What dpkg-shlibdeps cannot see: the Python module's own imports.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "python3, python3-numpy, libjs-three")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "man-db")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
include(CPack)
