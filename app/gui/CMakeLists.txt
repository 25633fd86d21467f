# binpick_gui: the workbench. workbench.* and jobs.cc are its state and actions (no ImGui);
# one file per panel draws them; script.cc runs UI actions headless; window.cc is the GLFW
# window. Depends on report (and through it workflows).
add_library(binpick_gui STATIC
  browser_panel.cc
  failures_panel.cc
  jobs.cc
  review.cc
  review_panel.cc
  replay_panel.cc
  retrain_panel.cc
  run_panel.cc
  script.cc
  trial_panel.cc
  view.cc
  window.cc
  workbench.cc
)
target_link_libraries(binpick_gui PUBLIC binpick_report PRIVATE glfw OpenGL::OpenGL)
binpick_set_warnings(binpick_gui)
