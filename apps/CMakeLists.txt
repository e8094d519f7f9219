add_subdirectory(viewer)
file(GLOB SLITVIEW_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/slitview/*.cpp)
add_executable(slitview ${SLITVIEW_APP_SOURCES})
target_include_directories(slitview PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/slitview)
target_link_libraries(slitview PRIVATE slitview_viewer slitview_renderer_gl slitview_simulator slitview_multiview slitview_renderer
  slitview_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)
