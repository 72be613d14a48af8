cmake_minimum_required(VERSION 3.18)
project(FaceKeep VERSION 0.1.0 LANGUAGES CXX)

option(FACEKEEP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(FACEKEEP_BUILD_PYTHON "Build the facekeep._native Python module" ON)
option(FACEKEEP_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(FACEKEEP_WERROR "Treat warnings as errors" OFF)
# Debian's Blender runs the system Python; build the module for that one, not
# for whichever python3 comes first on PATH.
set(FACEKEEP_PYTHON "/usr/bin/python3" CACHE FILEPATH "Python interpreter the module is built for (Blender's)")
# or, for a Python not installed here: its include folders and ABI tag (scripts/build/release.sh)
set(FACEKEEP_PYTHON_INCLUDE "" CACHE STRING "include folders of the Python to build for, instead of FACEKEEP_PYTHON's")
set(FACEKEEP_PYTHON_SOABI "" CACHE STRING "that Python's SOABI, e.g. cpython-311-x86_64-linux-gnu")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

add_subdirectory(native)

if(FACEKEEP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/native)
endif()
