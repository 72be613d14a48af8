find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc objdetect dnn)
# Embree 4 (Debian 13) or 3 (Debian 12): the same code (src/occluders.cpp)
find_package(embree 4 QUIET)
if(embree_FOUND)
  set(FACEKEEP_EMBREE 4)
else()
  find_package(embree 3 REQUIRED)
  set(FACEKEEP_EMBREE 3)
endif()
message(STATUS "FaceKeep: Embree ${embree_VERSION} (API ${FACEKEEP_EMBREE})")
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Threads REQUIRED)
# header-only; declared so that a GLM outside the system include path is found too
find_package(glm CONFIG REQUIRED)

set(FACEKEEP_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(FACEKEEP_WERROR)
  list(APPEND FACEKEEP_WARNINGS -Werror)
endif()

add_library(facekeep_core STATIC
  src/mesh.cpp
  src/occluders.cpp
  src/sampling.cpp
  src/detector.cpp
  src/blazeface.cpp
  src/scoring.cpp
  src/morphology.cpp
  src/groups.cpp
  src/weights.cpp
  src/simplify.cpp
  src/refit.cpp)
target_include_directories(facekeep_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(facekeep_core PUBLIC ${OpenCV_LIBS} PRIVATE embree glm::glm OpenMP::OpenMP_CXX Threads::Threads)
target_compile_options(facekeep_core PRIVATE ${FACEKEEP_WARNINGS})
target_compile_definitions(facekeep_core PRIVATE FACEKEEP_EMBREE=${FACEKEEP_EMBREE})

if(FACEKEEP_BUILD_PYTHON)
  set(Python_EXECUTABLE "${FACEKEEP_PYTHON}")
  file(GLOB FACEKEEP_BINDINGS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/*.cpp)
  if(FACEKEEP_PYTHON_INCLUDE)
    # a module for a Python that is not installed here, from its headers alone (the release
    # build, scripts/build/release.sh: the oldest Debian root, whose own Python is older than
    # Blender's). An extension module does not link libpython, so headers and the ABI tag are
    # all it needs; FACEKEEP_PYTHON only runs the build's helper scripts.
    if(NOT FACEKEEP_PYTHON_SOABI)
      message(FATAL_ERROR "FACEKEEP_PYTHON_INCLUDE needs FACEKEEP_PYTHON_SOABI (e.g. cpython-311-x86_64-linux-gnu)")
    endif()
    set(PYBIND11_NOPYTHON ON)
    find_package(pybind11 2.6 CONFIG REQUIRED)
    add_library(_native MODULE ${FACEKEEP_BINDINGS})
    target_include_directories(_native SYSTEM PRIVATE ${FACEKEEP_PYTHON_INCLUDE})
    target_link_libraries(_native PRIVATE pybind11::pybind11 facekeep_core)
    # what pybind11_add_module does: hidden symbols but the init function, no lib prefix, stripped
    set_target_properties(_native PROPERTIES PREFIX "" SUFFIX ".${FACEKEEP_PYTHON_SOABI}.so"
                                             CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
    target_link_options(_native PRIVATE -s)
    set(Python_VERSION "headers ${FACEKEEP_PYTHON_SOABI}")
  else()
    set(PYBIND11_FINDPYTHON ON)
    find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
    find_package(pybind11 2.6 CONFIG REQUIRED)
    pybind11_add_module(_native ${FACEKEEP_BINDINGS})
    target_link_libraries(_native PRIVATE facekeep_core)
  endif()
  # the API level the add-on expects is written once, in addon/facekeep/__init__.py
  file(STRINGS ${PROJECT_SOURCE_DIR}/addon/facekeep/__init__.py FACEKEEP_API_LINE REGEX "^NATIVE_API = [0-9]+")
  string(REGEX REPLACE "^NATIVE_API = ([0-9]+).*" "\\1" FACEKEEP_NATIVE_API "${FACEKEEP_API_LINE}")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/addon/facekeep/__init__.py)
  target_compile_definitions(_native PRIVATE FACEKEEP_VERSION="${PROJECT_VERSION}"
                                             FACEKEEP_NATIVE_API=${FACEKEEP_NATIVE_API})
  target_compile_options(_native PRIVATE -Wall -Wextra)
  # the module lands inside the add-on package: `import facekeep._native`
  # (the release build puts it into a copy of the add-on instead)
  set(FACEKEEP_ADDON_DIR ${PROJECT_SOURCE_DIR}/addon/facekeep CACHE PATH "where the module is written")
  set_target_properties(_native PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${FACEKEEP_ADDON_DIR}
                                           LIBRARY_OUTPUT_DIRECTORY_RELEASE ${FACEKEEP_ADDON_DIR}
                                           LIBRARY_OUTPUT_DIRECTORY_DEBUG ${FACEKEEP_ADDON_DIR})
  message(STATUS "FaceKeep: _native for ${Python_EXECUTABLE} (${Python_VERSION}) -> ${FACEKEEP_ADDON_DIR}")

  # self-contained (scripts/build/bundle_libs.py): after every link the libraries the module loads
  # beyond glibc are copied next to it into libs_cpXY/ with $ORIGIN run paths, so the zip
  # works on a machine without Debian's OpenCV and Embree
  find_program(FACEKEEP_PATCHELF patchelf)
  if(FACEKEEP_PATCHELF)
    add_custom_command(TARGET _native POST_BUILD
      COMMAND ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/build/bundle_libs.py $<TARGET_FILE:_native>
      VERBATIM)
  else()
    message(WARNING "FaceKeep: patchelf not found: the module will need the system's OpenCV and Embree")
  endif()

  # an add-on zip a user installs from Blender's preferences
  set(FACEKEEP_ZIP ${PROJECT_BINARY_DIR}/facekeep-addon-${PROJECT_VERSION}.zip)
  # (a custom target is always out of date: the zip is re-made on every build)
  add_custom_target(addon_zip ALL
    COMMAND ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/build/make_zip.py ${FACEKEEP_ADDON_DIR} ${FACEKEEP_ZIP}
    DEPENDS _native
    VERBATIM)
endif()

if(FACEKEEP_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_executable(facekeep_bench bench/bench_core.cpp)
    target_include_directories(facekeep_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/bench)
    find_package(OpenCV 4 REQUIRED COMPONENTS imgcodecs)
    target_link_libraries(facekeep_bench PRIVATE facekeep_core opencv_imgcodecs benchmark::benchmark)
    target_compile_definitions(facekeep_bench PRIVATE
      FACEKEEP_FIXTURES="${PROJECT_SOURCE_DIR}/tests/fixtures"
      FACEKEEP_CASCADES="/usr/share/opencv4")
  else()
    message(STATUS "FaceKeep: Google Benchmark not found, benchmarks are not built")
  endif()
  # the simplifier against meshoptimizer in one binary (the bench only: never the module)
  find_package(meshoptimizer CONFIG QUIET)
  if(meshoptimizer_FOUND)
    add_executable(facekeep_vs_meshopt bench/vs_meshopt.cpp)
    target_include_directories(facekeep_vs_meshopt PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
    target_link_libraries(facekeep_vs_meshopt PRIVATE facekeep_core meshoptimizer::meshoptimizer glm::glm)
  else()
    message(STATUS "FaceKeep: meshoptimizer not found (libmeshoptimizer-dev), facekeep_vs_meshopt is not built")
  endif()
endif()
