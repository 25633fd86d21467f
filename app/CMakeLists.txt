# app/: what binpick does with core, storage, render and the cell protocol, in rooms whose link
# lines keep one direction: cli -> gui -> report -> workflows -> core, storage, render, cell_rpc.
#   workflows  picking runs, the trial runner, training into a store, replay, failure analysis
#              (no CLI11, ImGui or GL)
#   report     trial pictures, replay frames, the HTML report (headless render, no ImGui window)
#   gui        the workbench: its state, its jobs, one file per panel, the script, the window
#   cli        the `binpick` command line, one file per command or group
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(glfw3 REQUIRED)
set(OpenGL_GL_PREFERENCE GLVND)
find_package(OpenGL REQUIRED COMPONENTS OpenGL)

add_subdirectory(cell_rpc)
add_subdirectory(workflows)
add_subdirectory(report)
add_subdirectory(gui)
add_subdirectory(cli)
