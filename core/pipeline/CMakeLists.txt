# binpick_pipeline: the picking pipeline from a depth frame to the chosen grasp (paper III).
# Depends on core and core/perception; no third-party types in its header.
add_library(binpick_pipeline picking_pipeline.cc)
target_link_libraries(binpick_pipeline PUBLIC binpick_perception binpick_core PRIVATE TBB::tbb)
binpick_set_warnings(binpick_pipeline)
