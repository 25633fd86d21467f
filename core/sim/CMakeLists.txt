# binpick_sim: the simulated picking cell (MuJoCo 2.2.2). Depends on core; MuJoCo stays inside.
find_package(mujoco REQUIRED)
find_package(nlohmann_json REQUIRED)

add_library(binpick_sim cell_settings.cc simulated_cell.cc)
target_link_libraries(binpick_sim PUBLIC binpick_core PRIVATE mujoco::mujoco nlohmann_json::nlohmann_json)
binpick_set_warnings(binpick_sim)
