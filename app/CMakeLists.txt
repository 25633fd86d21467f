# binpick: the command line. Depends on core, storage and render.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(glfw3 REQUIRED)
set(OpenGL_GL_PREFERENCE GLVND)
find_package(OpenGL REQUIRED COMPONENTS OpenGL)

add_subdirectory(cell_rpc)

add_library(binpick_app_lib STATIC
  cmd_cell.cc
  cmd_copy.cc
  cmd_curve.cc
  cmd_demo.cc
  cmd_failures.cc
  cmd_features.cc
  cmd_gui.cc
  cmd_learn.cc
  cmd_operating_point.cc
  cmd_pick.cc
  cmd_render.cc
  cmd_sim.cc
  cmd_store.cc
  cmd_synth.cc
  cmd_unpicked.cc
  common.cc
  failure_analysis.cc
  gui_failures.cc
  gui_replay.cc
  gui_script.cc
  gui_trial.cc
  gui_view.cc
  learning.cc
  pick_run.cc
  pick_trials.cc
  recording_cell.cc
  render_util.cc
  replay.cc
  replay_frames.cc
  report.cc
  sim_util.cc
  stored_features.cc
  view_cache.cc
  workbench.cc
)
target_include_directories(binpick_app_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(binpick_app_lib PUBLIC binpick_core binpick_pipeline binpick_render binpick_sim binpick_storage binpick_cell_rpc CLI11::CLI11 nlohmann_json::nlohmann_json
  PRIVATE glfw OpenGL::OpenGL)
target_compile_definitions(binpick_app_lib PRIVATE BINPICK_SOURCE_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets")
binpick_set_warnings(binpick_app_lib)

add_executable(binpick main.cc)
target_link_libraries(binpick PRIVATE binpick_app_lib)
binpick_set_warnings(binpick)
