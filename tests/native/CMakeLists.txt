find_package(GTest REQUIRED)
add_executable(facekeep_tests
  test_mesh.cpp
  test_sampling.cpp
  test_occluders.cpp
  test_scoring.cpp
  test_morphology.cpp
  test_groups.cpp
  test_weights.cpp
  test_detector.cpp
  test_blazeface.cpp
  test_simplify.cpp)
find_package(OpenCV 4 REQUIRED COMPONENTS imgcodecs)
target_link_libraries(facekeep_tests PRIVATE facekeep_core opencv_imgcodecs GTest::gtest GTest::gtest_main)
# the spheres the simplifier's tests and the benchmarks share
target_include_directories(facekeep_tests PRIVATE ${PROJECT_SOURCE_DIR}/native/bench)
target_compile_definitions(facekeep_tests PRIVATE
  FACEKEEP_FIXTURES="${PROJECT_SOURCE_DIR}/tests/fixtures"
  FACEKEEP_CASCADES="/usr/share/opencv4"
  FACEKEEP_MODELS="${PROJECT_SOURCE_DIR}/addon/facekeep/models")
include(GoogleTest)
gtest_discover_tests(facekeep_tests)
