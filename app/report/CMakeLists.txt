# binpick_report: a store's trials as pictures (off-screen, render/), replay frames, and the
# headless HTML report. Depends on workflows and render.
add_library(binpick_report STATIC
  part_picture.cc
  replay_frames.cc
  report.cc
  trial_pictures.cc
)
target_link_libraries(binpick_report PUBLIC binpick_workflows binpick_render
  PRIVATE nlohmann_json::nlohmann_json)
binpick_set_warnings(binpick_report)
