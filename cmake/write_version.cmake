# Writes rtmsk_version.hpp (the project's version and the git commit the
# tree is at) into OUT_DIR, at build time, and only when it changed, so
# `rtmsk --version` names the commit it was built from without rebuilding
# rtmsk on every build.
execute_process(COMMAND git -C "${SOURCE_DIR}" describe --always --dirty --abbrev=12 OUTPUT_VARIABLE commit OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR commit STREQUAL "")
  set(commit "unknown")
endif()
set(text "#pragma once\n// Written by cmake/write_version.cmake at build time.\ninline constexpr const char* kRtmskVersion = \"${VERSION}\";\ninline constexpr const char* kRtmskGitCommit = \"${commit}\";\n")
set(file "${OUT_DIR}/rtmsk_version.hpp")
if(EXISTS "${file}")
  file(READ "${file}" old)
endif()
if(NOT old STREQUAL text)
  file(WRITE "${file}" "${text}")
endif()
