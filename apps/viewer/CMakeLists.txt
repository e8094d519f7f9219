# slitview_viewer: the interactive viewer of `slitview view` (docs/viewer.md).
# The core (state, scripts, render and simulator workers) has no GL and no
# window; the window, ImGui and the panes are in the files named Window*,
# Pane*, TfEditor and Textures.
find_package(PkgConfig REQUIRED)
# Debian 12's libimgui-dev ships Dear ImGui 1.86 with its GLFW and OpenGL 3
# backends compiled into libimgui.a (their .cpp sources are not in the
# package; 1.86's imgui_impl_opengl3 loads GL itself, from libGL.so.1, which
# is the library GLFW's GLX context comes from).
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
file(GLOB SLITVIEW_VIEWER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(slitview_viewer STATIC ${SLITVIEW_VIEWER_SOURCES})
target_include_directories(slitview_viewer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(slitview_viewer
  PUBLIC slitview_simulator slitview_multiview slitview_renderer_gl slitview_renderer nlohmann_json::nlohmann_json
  PRIVATE slitview_warnings PkgConfig::IMGUI glfw ${CMAKE_DL_LIBS})
