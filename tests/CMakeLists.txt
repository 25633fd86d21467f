find_package(GTest REQUIRED)
find_package(nlohmann_json REQUIRED)
include(GoogleTest)

function(binpick_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main GTest::gmock binpick_core binpick_storage)
  target_compile_definitions(${name} PRIVATE
    BINPICK_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    BINPICK_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets")
  binpick_set_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

binpick_add_test(core_tests
  core/arm_kinematics_test.cc
  core/boosted_trees_test.cc
  core/cloud_index_test.cc
  core/depth_sensor_test.cc
  core/discriminator_test.cc
  core/evaluation_test.cc
  core/features_test.cc
  core/grasp_planner_test.cc
  core/grasp_selection_test.cc
  core/gripper_model_test.cc
  core/random_forest_test.cc
  core/linear_svm_test.cc
  core/part_model_test.cc
  core/pick_analysis_test.cc
  core/swept_volume_test.cc
  core/synthetic_scenes_test.cc
  core/target_surface_test.cc
)
find_package(ZLIB REQUIRED)
find_library(BINPICK_XGBOOST_LIB xgboost REQUIRED)
target_link_libraries(core_tests PRIVATE ZLIB::ZLIB ${BINPICK_XGBOOST_LIB})
binpick_add_test(storage_tests
  storage/cloud_io_test.cc
  storage/formats_test.cc
  storage/pick_record_test.cc
  storage/store_test.cc
)
find_package(SQLite3 REQUIRED)
target_link_libraries(storage_tests PRIVATE SQLite::SQLite3)
binpick_add_test(sim_tests sim/pose_estimation_test.cc sim/segmentation_test.cc
                 sim/simulated_cell_test.cc)
find_package(mujoco REQUIRED)
target_link_libraries(sim_tests PRIVATE binpick_sim binpick_perception mujoco::mujoco TBB::tbb)
binpick_add_test(render_tests render/render_test.cc)
target_link_libraries(render_tests PRIVATE binpick_render)
binpick_add_test(gui_tests gui/workbench_test.cc gui/learning_test.cc)
target_link_libraries(gui_tests PRIVATE binpick_app_lib nlohmann_json::nlohmann_json)
target_compile_definitions(gui_tests PRIVATE BINPICK_EXE="$<TARGET_FILE:binpick>")
add_dependencies(gui_tests binpick)
binpick_add_test(app_tests app/cli_test.cc app/failures_cli_test.cc app/pick_cli_test.cc app/sim_cli_test.cc
                 app/store_cli_test.cc app/render_cli_test.cc)
target_link_libraries(app_tests PRIVATE nlohmann_json::nlohmann_json SQLite::SQLite3 binpick_render)
target_compile_definitions(app_tests PRIVATE BINPICK_EXE="$<TARGET_FILE:binpick>"
  BINPICK_PROJECT_VERSION="${PROJECT_VERSION}")
add_dependencies(app_tests binpick)
