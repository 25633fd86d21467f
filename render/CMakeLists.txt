# binpick_render: the 3D renderer, charts and headless frames (OpenGL 3.3 core; EGL surfaceless
# when there is no display; Dear ImGui for text and charts). Depends on core.
set(OpenGL_GL_PREFERENCE GLVND)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(PkgConfig REQUIRED)
# Debian's libimgui-dev: the library with its GLFW and OpenGL3 backends, built against stb
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui stb)

add_library(binpick_render
  camera.cc
  charts.cc
  gl_context.cc
  headless_ui.cc
  image.cc
  pick_scene.cc
  renderer.cc
  scene.cc
  trial_scene.cc
)
target_include_directories(binpick_render PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(binpick_render
  # ImGui is public: the GUI and the report draw with it (charts.h takes its draw lists)
  PUBLIC binpick_core PkgConfig::IMGUI
  PRIVATE OpenGL::OpenGL OpenGL::EGL ${CMAKE_DL_LIBS})
target_compile_definitions(binpick_render PRIVATE
  BINPICK_FONT_FILE="/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")
binpick_set_warnings(binpick_render)
