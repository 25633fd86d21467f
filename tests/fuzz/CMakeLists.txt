# libFuzzer targets (BINPICK_FUZZ=ON, clang): the cell protocol's message handling of both ends
# and the readers of user files. scripts/fuzz.sh builds and runs them.
foreach(target cell_client_fuzz cell_server_fuzz readers_fuzz)
  add_executable(${target} ${target}.cc)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  binpick_set_warnings(${target})
endforeach()
target_link_libraries(cell_client_fuzz PRIVATE binpick_cell_rpc)
target_link_libraries(cell_server_fuzz PRIVATE binpick_cell_rpc)
target_link_libraries(readers_fuzz PRIVATE binpick_storage binpick_core)
add_custom_target(fuzzers DEPENDS cell_client_fuzz cell_server_fuzz readers_fuzz)
