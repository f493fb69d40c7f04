# SPDX-License-Identifier: MIT
# A CMake consumer of mdpm, the two ways docs/building.md describes
# (tests/consumer/firmware_test.sh and consumer_test.sh build it):
#   -DMDPM_SRC=/path/to/mdpm   add_subdirectory(lib/rt): the runtime's sources
#                              built here, as Zephyr, ESP-IDF or the Pico SDK do
#   -DMDPM_FIND=ON             find_package(mdpm) of an install (CMAKE_PREFIX_PATH)
# APP_DIR holds tests/consumer/firmware's app.c and boards and the generated
# fig1_metric.h.  On a bare-metal toolchain (CMAKE_SYSTEM_NAME Generic,
# cortex-m4f.cmake) app.elf is linked for QEMU mps2-an386.  -DMDPM_WANT_HOST=ON
# also builds host_app (host.c) against mdpm::mdpm, the compiler library.
cmake_minimum_required(VERSION 3.13)
project(mdpm_cmake_consumer C)

option(MDPM_FIND "use find_package(mdpm) instead of add_subdirectory" OFF)
option(MDPM_WANT_HOST "also build host_app against mdpm::mdpm" OFF)

if(MDPM_FIND)
  if(MDPM_WANT_HOST)
    find_package(mdpm 0.1 REQUIRED COMPONENTS mdpm_rt mdpm)
  else()
    find_package(mdpm 0.1 REQUIRED COMPONENTS mdpm_rt)
  endif()
  message(STATUS "found mdpm ${mdpm_VERSION} (mdpm_real: ${mdpm_RT_REAL}) in ${mdpm_DIR}")
else()
  add_subdirectory("${MDPM_SRC}/lib/rt" mdpm_rt)
endif()

if(APP_DIR)
  set(CMAKE_C_STANDARD 99)
  if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
    add_executable(app "${APP_DIR}/app.c" "${APP_DIR}/board.c")
    set_target_properties(app PROPERTIES SUFFIX ".elf")
    target_compile_options(app PRIVATE -ffreestanding)
    target_link_options(app PRIVATE -nostdlib -nostartfiles -T "${APP_DIR}/mps2-an386.ld"
                        -Wl,--gc-sections)
    target_link_libraries(app PRIVATE mdpm::mdpm_rt gcc)
  else()
    add_executable(app "${APP_DIR}/app.c" "${APP_DIR}/board_host.c")
    target_link_libraries(app PRIVATE mdpm::mdpm_rt)
  endif()
  target_include_directories(app PRIVATE "${APP_DIR}")
  target_compile_options(app PRIVATE -Wall -Wextra -Werror)
endif()

if(MDPM_WANT_HOST)
  add_executable(host_app "${CMAKE_CURRENT_LIST_DIR}/host.c")
  set_target_properties(host_app PROPERTIES C_STANDARD 99)
  target_compile_options(host_app PRIVATE -Wall -Wextra -Werror)
  target_link_libraries(host_app PRIVATE mdpm::mdpm)
endif()
