# binpick_cli and the `binpick` executable: one file per command or group of commands, the
# options they share (options.cc), the terminal's progress bar and Ctrl-C (terminal.h).
add_library(binpick_cli STATIC
  cmd_bop_eval.cc
  cmd_cell.cc
  cmd_clear.cc
  cmd_copy.cc
  cmd_demo.cc
  cmd_export.cc
  cmd_failures.cc
  cmd_features.cc
  cmd_gui.cc
  cmd_learn.cc
  cmd_learning_curve.cc
  cmd_nothing_to_pick.cc
  cmd_operating_point.cc
  cmd_part.cc
  cmd_pick.cc
  cmd_suspects.cc
  cmd_render.cc
  cmd_sim.cc
  cmd_store.cc
  cmd_synth.cc
  options.cc
  terminal.cc
)
target_link_libraries(binpick_cli PUBLIC binpick_gui CLI11::CLI11 PRIVATE nlohmann_json::nlohmann_json)
binpick_set_warnings(binpick_cli)

add_executable(binpick main.cc)
target_link_libraries(binpick PRIVATE binpick_cli)
binpick_set_warnings(binpick)
# where the README, the scripts and the docs run it from
set_target_properties(binpick PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/app)
