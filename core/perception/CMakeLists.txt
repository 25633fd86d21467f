# binpick_perception: the pipeline's perception on PCL: segmentation and pose estimation
# (CVFH/CRH + ICP). Depends on core; PCL stays inside the .cc files.
# PCL and TBB are found by the top-level CMakeLists.txt

add_library(binpick_perception segmentation.cc pose_estimation.cc)
target_include_directories(binpick_perception SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(binpick_perception PUBLIC binpick_core PRIVATE ${PCL_LIBRARIES} TBB::tbb)
binpick_set_warnings(binpick_perception)
# GCC 12 reports a false -Warray-bounds inside Eigen's Umeyama (SSE loads of a Vector3f), which
# PCL's point-to-point ICP instantiates in this file
set_source_files_properties(pose_estimation.cc PROPERTIES COMPILE_OPTIONS "-Wno-array-bounds")
