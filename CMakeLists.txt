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

# Warnings on and clean, for our own code only (generated DDS code is compiled separately).
set(OTOLITH_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
    -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual -Werror=return-type)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

add_subdirectory(controllers)
add_subdirectory(server)

if(OTOLITH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
