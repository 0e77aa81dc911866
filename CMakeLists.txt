cmake_minimum_required(VERSION 3.22)
project(maploc VERSION 0.1.0 LANGUAGES C CXX)

# ---- options ------------------------------------------------------------------------------
option(MAPLOC_WERROR "Treat warnings as errors (CI turns this on)" OFF)
set(MAPLOC_SANITIZE "" CACHE STRING "Sanitizers: address,undefined | thread | empty")
option(MAPLOC_BUILD_TESTS "Build the Catch2 test suite" ON)
option(MAPLOC_BUILD_JAVA "Build the Java jar of the message types (for lcm-spy)" ON)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
# Release builds are what we benchmark; -march stays generic so a binary runs on any x86-64-v2 host.
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")
add_compile_options(-msse4.2 -mpopcnt)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(MaplocHelpers)
maploc_setup_warnings_and_sanitizers()

# ---- dependencies -------------------------------------------------------------------------
find_package(Threads REQUIRED)
find_package(lcm 1.5 CONFIG REQUIRED)   # from the venv's LCM 1.5.3 wheel (scripts/setup)
include(${LCM_USE_FILE})
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs features2d video calib3d)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Catch2 REQUIRED)
include(Catch)
find_package(CHOLMOD REQUIRED)          # cmake/FindCHOLMOD.cmake (SuiteSparse ships no config)
find_package(Osmium REQUIRED)           # cmake/FindOsmium.cmake (header-only + expat, bz2, zlib)
find_package(GeographicLib REQUIRED)    # cmake/FindGeographicLib.cmake
find_package(nanoflann QUIET)
if(MAPLOC_BUILD_JAVA)
  find_package(Java COMPONENTS Development QUIET)
endif()

enable_testing()

# ---- the project ----------------------------------------------------------------------------
add_subdirectory(lcmtypes)
add_subdirectory(modules/common)
add_subdirectory(runtime)
foreach(m camera vo placerec map mcl landmarks graph)
  add_subdirectory(modules/${m})
endforeach()
add_subdirectory(tools)
add_subdirectory(tests)
