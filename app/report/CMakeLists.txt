# binpick_report: a store's trials as pictures (off-screen, render/), replay frames, the headless
# HTML report and the MCAP export. Depends on workflows and render.
add_library(binpick_report STATIC
  bop_eval.cc
  bop_export.cc
  foxglove.cc
  mcap_export.cc
  part_picture.cc
  replay_frames.cc
  report.cc
  trial_pictures.cc
)
target_link_libraries(binpick_report PUBLIC binpick_workflows binpick_render
  PRIVATE nlohmann_json::nlohmann_json)
binpick_set_warnings(binpick_report)
