# simulator core: eye model, slit visibility, eye views, tearing metrics; consumes images only. No GL,
# no rendering method: it links the multiview core (display geometry, frames, quilts) and images.
file(GLOB SLITVIEW_SIMULATOR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(SLITVIEW_SIMULATOR_SOURCES)
  add_library(slitview_simulator STATIC ${SLITVIEW_SIMULATOR_SOURCES})
else()
  add_library(slitview_simulator INTERFACE)
endif()
add_library(slitview::simulator ALIAS slitview_simulator)
if(SLITVIEW_SIMULATOR_SOURCES)
  target_include_directories(slitview_simulator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  # nlohmann_json is public (Report.h); OpenImageIO only for animated GIFs (Draw.cpp).
  target_link_libraries(slitview_simulator PUBLIC slitview_multiview nlohmann_json::nlohmann_json
    PRIVATE slitview_warnings PkgConfig::OIIO)
else()
  target_include_directories(slitview_simulator INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(slitview_simulator INTERFACE slitview_multiview)
endif()

# bench_simulator: the orthographic eye view of a 1920x1080 display from 16 frames, and friends.
if(SLITVIEW_WITH_BENCHMARKS AND SLITVIEW_SIMULATOR_SOURCES)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_executable(bench_simulator ${CMAKE_CURRENT_SOURCE_DIR}/bench/eye_view_bench.cpp)
    target_link_libraries(bench_simulator PRIVATE slitview_simulator slitview_warnings benchmark::benchmark)
  else()
    message(STATUS "Google Benchmark not found: bench_simulator is not built")
  endif()
endif()
