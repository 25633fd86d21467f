# binpick_workflows: picking runs and the trial runner, the recording cell, assets, the view
# cache, training into a store, stored features, failure analysis, replay. No CLI11, ImGui or
# GL: what it does is reported through return values and callbacks (progress.h).
add_library(binpick_workflows STATIC
  assets.cc
  bins.cc
  cell_run.cc
  failure_analysis.cc
  learning.cc
  parallel.cc
  picking_run.cc
  recording_cell.cc
  replay.cc
  stored_features.cc
  suspects.cc
  stores.cc
  text.cc
  training.cc
  trial_json.cc
  trial_runner.cc
  view_cache.cc
)
target_include_directories(binpick_workflows PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(binpick_workflows
  PUBLIC binpick_core binpick_pipeline binpick_sim binpick_storage binpick_cell_rpc
  PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(binpick_workflows PRIVATE BINPICK_SOURCE_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets")
binpick_set_warnings(binpick_workflows)
