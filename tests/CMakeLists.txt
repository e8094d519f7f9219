# One GoogleTest program per file tests/<module>/<name>_test.cpp, named
# <module>_<name>. Tests find data through SLITVIEW_DATA_DIR and write their
# failure images under build/tests/output.
# libFuzzer harnesses (tests/fuzz, clang only; scripts/fuzz.sh builds and runs them).
option(SLITVIEW_FUZZ "Build the libFuzzer harnesses in tests/fuzz (clang only)" OFF)
if(SLITVIEW_FUZZ)
  add_subdirectory(fuzz)
endif()

# The CI's robustness tests (tests/fuzz/CiTests.cmake): a sanitized subset
# and each fuzz harness, from one instrumented build in <build>/robustness.
option(SLITVIEW_CI_ROBUSTNESS "Add the robustness tests (sanitized subset, fuzz harnesses) to this build's ctest" ON)
if(SLITVIEW_CI_ROBUSTNESS AND NOT SLITVIEW_FUZZ AND NOT SLITVIEW_SANITIZE)
  include(${CMAKE_CURRENT_SOURCE_DIR}/fuzz/CiTests.cmake)
endif()

find_package(GTest REQUIRED)
include(GoogleTest)

set(SLITVIEW_TEST_OUTPUT ${CMAKE_BINARY_DIR}/tests/output)

# tests/support: paths, the slitview binary, failure images (TestSupport) and
# the GL method tests' fixtures (GlTestSupport), built once for every program.
add_library(slitview_test_support STATIC support/TestSupport.cpp support/GlTestSupport.cpp)
target_include_directories(slitview_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(slitview_test_support PUBLIC slitview_renderer_gl slitview_simulator slitview_multiview
  slitview_renderer GTest::gtest nlohmann_json::nlohmann_json PRIVATE slitview_warnings ZLIB::ZLIB)
target_compile_definitions(slitview_test_support PUBLIC
  SLITVIEW_TEST_OUTPUT="${SLITVIEW_TEST_OUTPUT}"
  SLITVIEW_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  SLITVIEW_BINARY="$<TARGET_FILE:slitview>")
file(GLOB SLITVIEW_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*_test.cpp)
foreach(src ${SLITVIEW_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  get_filename_component(dir ${src} DIRECTORY)
  get_filename_component(module ${dir} NAME)
  string(REGEX REPLACE "_test$" "" name ${name})
  set(target test_${module}_${name})
  add_executable(${target} ${src})
  target_link_libraries(${target} PRIVATE slitview_test_support slitview_warnings GTest::gtest_main)
  if(module STREQUAL "viewer")
    target_link_libraries(${target} PRIVATE slitview_viewer)
  endif()
  add_dependencies(${target} slitview)
  gtest_discover_tests(${target} TEST_PREFIX "${module}." DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "SLITVIEW_DATA_DIR=${SLITVIEW_DATA_DIR}")
endforeach()
