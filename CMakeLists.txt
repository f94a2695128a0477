cmake_minimum_required(VERSION 3.22)
project(otolith VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(OTOLITH_BUILD_TESTS "Build the test suite" ON)
option(OTOLITH_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(OTOLITH_FUZZ "Build the libFuzzer targets (clang; everything then built with ASan/UBSan)" OFF)
option(OTOLITH_SANITIZE "Build everything with -fsanitize=address,undefined" OFF)

if(OTOLITH_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "OTOLITH_FUZZ needs clang (e.g. CXX=clang++ CC=clang)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(OTOLITH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Warnings on and clean, for our own code only (generated DDS code is compiled separately).
set(OTOLITH_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
    -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual -Werror=return-type)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

add_subdirectory(controllers)
add_subdirectory(server)
include(cmake/packaging.cmake)

if(OTOLITH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(OTOLITH_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
