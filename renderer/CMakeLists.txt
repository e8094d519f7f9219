# renderer core: volumes, readers, transfer functions, images, cameras,
# the CPU reference renderer and the cpu method (src/cpu). No GL in its headers or sources.
file(GLOB SLITVIEW_RENDERER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/src/cpu/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/reference/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/src/surfaces/*.cpp)
add_library(slitview_renderer STATIC ${SLITVIEW_RENDERER_SOURCES})
add_library(slitview::renderer ALIAS slitview_renderer)
target_include_directories(slitview_renderer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                             PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(slitview_renderer PRIVATE SLITVIEW_DATA_DIR="${SLITVIEW_DATA_DIR}")
target_link_libraries(slitview_renderer
  PUBLIC glm::glm Threads::Threads
  PRIVATE slitview_warnings nlohmann_json::nlohmann_json PkgConfig::OIIO ZLIB::ZLIB TBB::tbb PkgConfig::HWY PkgConfig::ASSIMP
          gdcmMSFF gdcmDSED gdcmCommon)
target_include_directories(slitview_renderer PRIVATE ${GDCM_INCLUDE_DIRS})

# renderer GL: the GL context (OSMesa, EGL, GLFW), the GL function table and
# the GL rendering methods. Its public headers include no GL either.
file(GLOB SLITVIEW_RENDERER_GL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gl/src/*.cpp)
add_library(slitview_renderer_gl STATIC ${SLITVIEW_RENDERER_GL_SOURCES})
add_library(slitview::renderer_gl ALIAS slitview_renderer_gl)
target_include_directories(slitview_renderer_gl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/gl/include
                                                PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/gl/src)
target_link_libraries(slitview_renderer_gl
  PUBLIC slitview_renderer
  PRIVATE slitview_warnings PkgConfig::OSMESA PkgConfig::EGL ${CMAKE_DL_LIBS})
if(SLITVIEW_WITH_GLFW)
  target_link_libraries(slitview_renderer_gl PRIVATE glfw)
  target_compile_definitions(slitview_renderer_gl PRIVATE SLITVIEW_WITH_GLFW=1)
endif()

# bench_renderer_cpu: the cpu method's samples/s against the machine's trilinear peak.
if(SLITVIEW_WITH_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_executable(bench_renderer_cpu ${CMAKE_CURRENT_SOURCE_DIR}/bench/cpu_bench.cpp)
    target_include_directories(bench_renderer_cpu PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
    target_link_libraries(bench_renderer_cpu PRIVATE slitview_renderer slitview_multiview slitview_warnings
                          benchmark::benchmark)
  else()
    message(STATUS "Google Benchmark not found: bench_renderer_cpu is not built")
  endif()
endif()
