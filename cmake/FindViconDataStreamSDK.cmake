# Finds Vicon's DataStream SDK (C++ API), which Debian does not package.
# A lab downloads it from Vicon (or builds Vicon's published MIT source) and
# points ViconDataStreamSDK_ROOT (a CMake or environment variable) at the
# folder holding DataStreamClient.h and libViconDataStreamSDK_CPP.so.
#
# Defines ViconDataStreamSDK_FOUND, ViconDataStreamSDK_INCLUDE_DIR,
# ViconDataStreamSDK_LIBRARY and the imported target Vicon::DataStreamSDK.
find_path(ViconDataStreamSDK_INCLUDE_DIR DataStreamClient.h
          HINTS ${ViconDataStreamSDK_ROOT} ENV ViconDataStreamSDK_ROOT
          PATH_SUFFIXES include ViconDataStreamSDK_CPP include/ViconDataStreamSDK_CPP)
find_library(ViconDataStreamSDK_LIBRARY NAMES ViconDataStreamSDK_CPP
             HINTS ${ViconDataStreamSDK_ROOT} ENV ViconDataStreamSDK_ROOT
             PATH_SUFFIXES lib lib64 Linux64)

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(ViconDataStreamSDK
  REQUIRED_VARS ViconDataStreamSDK_LIBRARY ViconDataStreamSDK_INCLUDE_DIR
  REASON_FAILURE_MESSAGE "Vicon's DataStream SDK is not a Debian package: download it from vicon.com (DataStream SDK, Linux64) and configure with -DViconDataStreamSDK_ROOT=<folder with DataStreamClient.h and libViconDataStreamSDK_CPP.so>, or build with -DRTMSK_WITH_VICON=OFF")

if(ViconDataStreamSDK_FOUND AND NOT TARGET Vicon::DataStreamSDK)
  add_library(Vicon::DataStreamSDK SHARED IMPORTED)
  set_target_properties(Vicon::DataStreamSDK PROPERTIES IMPORTED_LOCATION ${ViconDataStreamSDK_LIBRARY}
                        INTERFACE_INCLUDE_DIRECTORIES ${ViconDataStreamSDK_INCLUDE_DIR})
endif()
mark_as_advanced(ViconDataStreamSDK_INCLUDE_DIR ViconDataStreamSDK_LIBRARY)
