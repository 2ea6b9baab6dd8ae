cmake_minimum_required(VERSION 3.22)
project(deformservo VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Uncalibrated visual servoing of elastic deformations")

option(DEFORMSERVO_BUILD_TESTS "Build the GoogleTest suites" ON)
option(DEFORMSERVO_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(DEFORMSERVO_BUILD_EXAMPLES "Build the examples" ON)
option(DEFORMSERVO_WERROR "Treat warnings as errors in deformservo's own targets" ON)
option(DEFORMSERVO_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
set(DEFORMSERVO_DEBUG_INFO lines CACHE STRING
    "Debug info in builds that have it (Debug, RelWithDebInfo): lines or full")
set_property(CACHE DEFORMSERVO_DEBUG_INFO PROPERTY STRINGS lines full)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(DeformservoDependencies)
include(DeformservoTargets)

# Everything built lands in build/bin and build/lib.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

add_subdirectory(lcmtypes)
add_subdirectory(src)
include(DeformservoInstall)

if(DEFORMSERVO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DEFORMSERVO_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(DEFORMSERVO_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
