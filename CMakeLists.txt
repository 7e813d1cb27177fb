cmake_minimum_required(VERSION 3.25)
project(rtmsk VERSION 0.1.0 LANGUAGES C CXX)

# C++17: Simbody 3.7 headers are ambiguous under C++20 comparison rules.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The core links into driver plugins (shared objects), so everything is PIC.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# Debian builds Simbody without NDEBUG, and NDEBUG changes the layout of
# classes in Simbody's headers (StateImpl.h): defining it here corrupts memory
# inside Simbody. So Release keeps NDEBUG off and silences Eigen's checks instead.
set(CMAKE_CXX_FLAGS_RELEASE "-O3")
add_compile_definitions(EIGEN_NO_DEBUG)

# Every dependency is a Debian 12 package, installed by .ci/setup.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Simbody 3.7 REQUIRED)
find_package(tinyxml2 REQUIRED)
find_package(GTest REQUIRED)

# Where tests and benchmarks find ../shared/data (overridable with RTMSK_DATA).
get_filename_component(RTMSK_DEFAULT_DATA "${CMAKE_SOURCE_DIR}/../shared/data" ABSOLUTE)

enable_testing()
# Debian's python3 (not a user's pyenv) is the one python3-pybind11 and numpy serve.
if(EXISTS /usr/bin/python3 AND NOT Python_EXECUTABLE)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG REQUIRED)

add_subdirectory(shm)
add_subdirectory(plugins)
add_subdirectory(engine)
add_subdirectory(tests)
add_subdirectory(bench)
