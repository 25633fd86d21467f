# binpick_perception: the pipeline's perception on PCL: segmentation and pose estimation
# (CVFH/CRH + ICP). Depends on core; PCL stays inside view_matching.cc, pose_model.cc and
# segmentation.cc.
# PCL and TBB are found by the top-level CMakeLists.txt

add_library(binpick_perception
  face_placement.cc
  frame_explanation.cc
  pose_estimation.cc
  pose_gates.cc
  prior_keeping.cc
  pose_model.cc
  segment_joining.cc
  segmentation.cc
  view_database.cc
  view_matching.cc
)
target_include_directories(binpick_perception SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(binpick_perception PUBLIC binpick_core PRIVATE ${PCL_LIBRARIES} TBB::tbb)
binpick_set_warnings(binpick_perception)
# GCC 12 reports a false -Warray-bounds inside Eigen's Umeyama (SSE loads of a Vector3f), which
# our point-to-point ICP instantiates in this file
set_source_files_properties(pose_model.cc PROPERTIES COMPILE_OPTIONS "-Wno-array-bounds")
