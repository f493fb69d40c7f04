# SPDX-License-Identifier: MIT
# lib/rt/CMakeLists.txt -- the mdpm runtime for CMake-built firmware
# (Zephyr, ESP-IDF, the Pico SDK, any CMake project):
#
#   add_subdirectory(path/to/mdpm/lib/rt mdpm_rt)
#   target_link_libraries(app PRIVATE mdpm::mdpm_rt)
#
# One static library of the runtime's sources, built with the parent's
# compiler and flags, exactly the objects Meson builds (lib/rt/meson.build;
# tests/cmake/cmake_test.sh checks that the two source lists agree).  It
# needs no GLPK, malloc, stdio or libm.  The one build setting is the
# runtime's arithmetic type, a cache option with Meson's default:
#
#   MDPM_RT_REAL  auto | double | float   (Meson: -Drt_real)
#     auto: float on a bare-metal system (CMAKE_SYSTEM_NAME Generic, as
#     ESP-IDF and the Pico SDK set it, or Zephyr), double otherwise.
#
# double defines MDPM_RT_DOUBLE=1 for the library and, PUBLIC, for every
# target that links it, as Meson's dependency and mdpm_rt.pc do, so
# caller and library always agree on mdpm_real (mdpm_rt.h).
cmake_minimum_required(VERSION 3.13)

# The version is meson.build's project() version, the only place it is written.
file(STRINGS "${CMAKE_CURRENT_LIST_DIR}/../../meson.build" _mdpm_version_line
     REGEX "^[ \t]*version[ \t]*:[ \t]*'[0-9]+\\.[0-9]+\\.[0-9]+'" LIMIT_COUNT 1)
string(REGEX REPLACE ".*'([0-9]+\\.[0-9]+\\.[0-9]+)'.*" "\\1" _mdpm_version "${_mdpm_version_line}")
if(NOT _mdpm_version MATCHES "^[0-9]+\\.[0-9]+\\.[0-9]+$")
  message(FATAL_ERROR "mdpm: no version found in ${CMAKE_CURRENT_LIST_DIR}/../../meson.build")
endif()
project(mdpm_rt VERSION ${_mdpm_version} LANGUAGES C)

set(MDPM_RT_REAL "auto" CACHE STRING "arithmetic type of the mdpm runtime: auto, double or float")
set_property(CACHE MDPM_RT_REAL PROPERTY STRINGS auto double float)
set(_mdpm_real "${MDPM_RT_REAL}")
if(_mdpm_real STREQUAL "auto")
  if(CMAKE_SYSTEM_NAME STREQUAL "Generic" OR CMAKE_SYSTEM_NAME STREQUAL "Zephyr")
    set(_mdpm_real float)
  else()
    set(_mdpm_real double)
  endif()
elseif(NOT _mdpm_real STREQUAL "double" AND NOT _mdpm_real STREQUAL "float")
  message(FATAL_ERROR "mdpm: MDPM_RT_REAL must be auto, double or float, not '${MDPM_RT_REAL}'")
endif()

add_library(mdpm_rt STATIC
  metric.c classify.c crc32.c strerror.c states.c learner.c goals.c)
add_library(mdpm::mdpm_rt ALIAS mdpm_rt)
target_include_directories(mdpm_rt PUBLIC "${CMAKE_CURRENT_LIST_DIR}/../../include")
if(_mdpm_real STREQUAL "double")
  target_compile_definitions(mdpm_rt PUBLIC MDPM_RT_DOUBLE=1)
endif()
# C99, as the Meson build; the header also compiles as C++ for the caller.
set_target_properties(mdpm_rt PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
include(CheckCCompilerFlag)
check_c_compiler_flag(-ffreestanding MDPM_CC_FREESTANDING)
if(MDPM_CC_FREESTANDING)
  target_compile_options(mdpm_rt PRIVATE -ffreestanding)
endif()
set(MDPM_RT_REAL_RESOLVED "${_mdpm_real}" CACHE INTERNAL "the runtime's mdpm_real")
message(STATUS "mdpm runtime ${PROJECT_VERSION}: mdpm_real is ${_mdpm_real}")
