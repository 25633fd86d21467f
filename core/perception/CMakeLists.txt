# binpick_perception: the pipeline's perception on PCL (segmentation; pose estimation comes
# with it). Depends on core; PCL stays inside the .cc files.
# PCL is found by the top-level CMakeLists.txt

add_library(binpick_perception segmentation.cc)
target_include_directories(binpick_perception SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(binpick_perception PUBLIC binpick_core PRIVATE ${PCL_LIBRARIES})
binpick_set_warnings(binpick_perception)
