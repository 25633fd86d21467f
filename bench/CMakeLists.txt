find_package(benchmark REQUIRED)
find_package(PCL 1.13 REQUIRED COMPONENTS common filters)

add_executable(binpick_bench core_bench.cc)
target_include_directories(binpick_bench SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(binpick_bench PRIVATE binpick_core benchmark::benchmark ${PCL_LIBRARIES})
binpick_set_warnings(binpick_bench)

add_executable(binpick_store_bench store_bench.cc)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
target_link_libraries(binpick_store_bench PRIVATE binpick_core binpick_storage PkgConfig::LIBPQ)
binpick_set_warnings(binpick_store_bench)

add_executable(binpick_sim_bench sim_bench.cc)
target_link_libraries(binpick_sim_bench PRIVATE binpick_core binpick_perception binpick_sim)
binpick_set_warnings(binpick_sim_bench)

add_executable(binpick_pose_bench pose_bench.cc)
target_link_libraries(binpick_pose_bench PRIVATE binpick_core binpick_perception binpick_sim binpick_render)
binpick_set_warnings(binpick_pose_bench)

add_executable(binpick_render_bench render_bench.cc)
target_link_libraries(binpick_render_bench PRIVATE binpick_gui)
binpick_set_warnings(binpick_render_bench)

add_executable(binpick_gui_bench gui_bench.cc)
target_link_libraries(binpick_gui_bench PRIVATE binpick_gui)
binpick_set_warnings(binpick_gui_bench)
