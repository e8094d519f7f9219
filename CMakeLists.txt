cmake_minimum_required(VERSION 3.25)
project(slitview VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SLITVIEW_WITH_GLFW "Build the GLFW (windowed) GL context" ON)
option(SLITVIEW_WITH_TESTS "Build the tests" ON)
option(SLITVIEW_WITH_BENCHMARKS "Build the Google Benchmark programs" ON)
option(SLITVIEW_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)

find_program(SLITVIEW_CCACHE ccache)
if(SLITVIEW_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${SLITVIEW_CCACHE})
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# Warnings, shared by every target.
add_library(slitview_warnings INTERFACE)
target_compile_options(slitview_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-missing-field-initializers)
if(SLITVIEW_SANITIZE)
  target_compile_options(slitview_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(slitview_warnings INTERFACE -fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(TBB REQUIRED)
find_package(glm REQUIRED)
find_package(ZLIB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GDCM REQUIRED)
find_package(PkgConfig REQUIRED)
# OpenImageIO through pkg-config: Debian 12's CMake config of OpenImageIO
# names /usr/include/opencv4 as an include folder even when OpenCV's headers
# are not installed, which CMake refuses.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
# Google Highway (SIMD with runtime dispatch) for the cpu method.
pkg_check_modules(HWY REQUIRED IMPORTED_TARGET libhwy)
# Assimp: mesh files (OBJ, PLY, STL) for the scene's opaque surfaces.
pkg_check_modules(ASSIMP REQUIRED IMPORTED_TARGET assimp)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)
if(SLITVIEW_WITH_GLFW)
  find_package(glfw3 3.3 REQUIRED)
endif()

# Where the set-up script puts the data sets; baked in as the default search path.
set(SLITVIEW_DATA_DIR "${CMAKE_SOURCE_DIR}/data" CACHE PATH "slitview data folder")

add_subdirectory(renderer)
add_subdirectory(multiview)
add_subdirectory(simulator)
add_subdirectory(apps)

if(SLITVIEW_WITH_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
