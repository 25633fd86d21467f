# binpick_core: the paper's algorithms. Depends on no other folder of ours; no I/O of its own.
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel)
find_package(ZLIB REQUIRED)
find_library(BINPICK_LIBLINEAR linear REQUIRED)
find_path(BINPICK_LIBLINEAR_INCLUDE linear.h REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(orocos_kdl REQUIRED)
# Debian's xgboost-config.cmake checks for /usr/bin/xgboost, which libxgboost-dev does not ship:
# find the library and header as for liblinear
find_library(BINPICK_XGBOOST xgboost REQUIRED)
find_path(BINPICK_XGBOOST_INCLUDE xgboost/c_api.h REQUIRED)

find_package(PNG REQUIRED)

add_library(binpick_core
  arm_kinematics.cc
  bin_clearing.cc
  bin_model.cc
  boosted_trees.cc
  camera.cc
  cloud_index.cc
  depth_sensor.cc
  discriminator.cc
  error.cc
  evaluation.cc
  numbers.cc
  features.cc
  file_io.cc
  geometry.cc
  grasp_planner.cc
  grasp_success.cc
  grasp_selection.cc
  gripper_model.cc
  linear_svm.cc
  mesh_analysis.cc
  part_check.cc
  part_model.cc
  random.cc
  random_forest.cc
  outcome_sensor.cc
  pick_analysis.cc
  png.cc
  pose_error.cc
  robot_cell.cc
  swept_volume.cc
  synthetic_scenes.cc
  target_surface.cc
  version.cc
)
# the version of project(), in one file only: a new version recompiles nothing else
set_source_files_properties(version.cc PROPERTIES COMPILE_DEFINITIONS
  BINPICK_VERSION="${PROJECT_VERSION}")
target_include_directories(binpick_core PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(binpick_core SYSTEM PRIVATE ${BINPICK_LIBLINEAR_INCLUDE} ${BINPICK_XGBOOST_INCLUDE} ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(binpick_core
  PUBLIC Eigen3::Eigen
  PRIVATE ${BINPICK_LIBLINEAR} ${BINPICK_XGBOOST} TBB::tbb ${orocos_kdl_LIBRARIES} ZLIB::ZLIB PNG::PNG nlohmann_json::nlohmann_json
          VTK::CommonCore VTK::CommonDataModel)
binpick_set_warnings(binpick_core)
add_subdirectory(sim)
add_subdirectory(perception)
add_subdirectory(pipeline)
