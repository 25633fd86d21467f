find_package(GTest REQUIRED)
find_package(nlohmann_json REQUIRED)
include(GoogleTest)

# The store's tests run on both back ends: ctest starts a throw-away PostgreSQL cluster (its own
# folder, a Unix socket, no TCP port) before the first test that needs it and stops it after the
# last (scripts/pg-cluster.sh; the fixture 'postgres').
string(MD5 binpick_build_hash "${CMAKE_BINARY_DIR}")
string(SUBSTRING "${binpick_build_hash}" 0 8 binpick_build_hash)
set(BINPICK_TEST_PG_DIR "/tmp/binpick-pg-${binpick_build_hash}")
set(BINPICK_TEST_PG_URL "postgresql:///postgres?host=${BINPICK_TEST_PG_DIR}&port=5432&user=binpick")
add_test(NAME postgres_cluster_start
         COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/pg-cluster.sh start ${BINPICK_TEST_PG_DIR})
add_test(NAME postgres_cluster_stop
         COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/pg-cluster.sh stop ${BINPICK_TEST_PG_DIR})
set_tests_properties(postgres_cluster_start PROPERTIES FIXTURES_SETUP postgres)
set_tests_properties(postgres_cluster_stop PROPERTIES FIXTURES_CLEANUP postgres)
# The sources as .clang-format lays them out (scripts/check-format.sh; clang-format is in
# scripts/debian-packages.txt, so the test command installs it).
add_test(NAME style_clang_format COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check-format.sh)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)

# binpick_add_test(name [POSTGRES] [ONE_PROCESS pattern] sources...): a GoogleTest executable,
# each test a ctest test; POSTGRES: its tests get the cluster ($BINPICK_TEST_POSTGRES,
# tests/test_postgres.h); ONE_PROCESS: the tests the gtest pattern matches are one ctest test,
# `name:pattern`, run in one process, for suites whose fixture is built once a process and
# shared (the pose estimators: 1.5 s of CPU each). Every test's
# processes keep the pose estimator's view databases in the build's own folder
# (app/view_cache.h), never in the user's cache. (ENVIRONMENT_MODIFICATION: gtest_discover_tests
# keeps only the first of a list of a property's values, so ENVIRONMENT holds the one variable
# of the cluster.)
set(BINPICK_TEST_VIEW_CACHE "BINPICK_CACHE_DIR=set:${CMAKE_BINARY_DIR}/test-fixtures/views")
function(binpick_add_test name)
  cmake_parse_arguments(ARG "POSTGRES" "ONE_PROCESS" "" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main GTest::gmock binpick_core binpick_storage)
  target_compile_definitions(${name} PRIVATE
    BINPICK_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    BINPICK_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets")
  binpick_set_warnings(${name})
  set(filter "")
  if(ARG_ONE_PROCESS)
    set(filter TEST_FILTER "-${ARG_ONE_PROCESS}")
    add_test(NAME ${name}:${ARG_ONE_PROCESS} COMMAND ${name} --gtest_filter=${ARG_ONE_PROCESS})
    # (90 min: the pose tests take 26 s in one process, 49 min on the sanitizer build beside the
    # rest of the suite)
    set_tests_properties(${name}:${ARG_ONE_PROCESS} PROPERTIES TIMEOUT 5400
                         ENVIRONMENT_MODIFICATION "${BINPICK_TEST_VIEW_CACHE}")
  endif()
  if(ARG_POSTGRES)
    target_link_libraries(${name} PRIVATE PkgConfig::LIBPQ)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 ${filter}
                         PROPERTIES FIXTURES_REQUIRED postgres
                         ENVIRONMENT "BINPICK_TEST_POSTGRES=${BINPICK_TEST_PG_URL}"
                         ENVIRONMENT_MODIFICATION "${BINPICK_TEST_VIEW_CACHE}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 ${filter} PROPERTIES
                         ENVIRONMENT_MODIFICATION "${BINPICK_TEST_VIEW_CACHE}")
  endif()
endfunction()

binpick_add_test(core_tests
  core/arm_kinematics_test.cc
  core/boosted_trees_test.cc
  core/cloud_index_test.cc
  core/depth_sensor_test.cc
  core/discriminator_test.cc
  core/enum_names_test.cc
  core/evaluation_test.cc
  core/features_test.cc
  core/grasp_planner_test.cc
  core/grasp_selection_test.cc
  core/grasp_success_test.cc
  core/gripper_model_test.cc
  core/random_forest_test.cc
  core/linear_svm_test.cc
  core/numbers_test.cc
  core/outcome_sensor_test.cc
  core/bin_clearing_test.cc
  core/part_check_test.cc
  core/part_model_test.cc
  core/pick_analysis_test.cc
  core/swept_volume_test.cc
  core/synthetic_scenes_test.cc
  core/target_surface_test.cc
)
find_package(ZLIB REQUIRED)
find_library(BINPICK_XGBOOST_LIB xgboost REQUIRED)
target_link_libraries(core_tests PRIVATE ZLIB::ZLIB ${BINPICK_XGBOOST_LIB})
binpick_add_test(storage_tests POSTGRES
  storage/candidate_pack_test.cc
  storage/cloud_io_test.cc
  storage/formats_test.cc
  storage/import_meta_test.cc
  storage/mcap_test.cc
  storage/pick_record_test.cc
  storage/store_backends_test.cc
  storage/store_test.cc
)
find_package(SQLite3 REQUIRED)
target_link_libraries(storage_tests PRIVATE SQLite::SQLite3)
binpick_add_test(sim_tests ONE_PROCESS PoseEstimation*
                 core/perception/pose_estimation_test.cc core/perception/segmentation_test.cc
                 core/perception/incremental_perception_test.cc
                 core/sim/simulated_cell_test.cc)
find_package(mujoco REQUIRED)
target_link_libraries(sim_tests PRIVATE binpick_sim binpick_perception mujoco::mujoco TBB::tbb)
binpick_add_test(render_tests render/render_test.cc)
target_link_libraries(render_tests PRIVATE binpick_render)
binpick_add_test(gui_tests app/gui/workbench_test.cc app/gui/run_engine_test.cc
                 app/workflows/learning_test.cc app/workflows/view_cache_test.cc
                 app/workflows/pick_crew_test.cc app/workflows/decide_test.cc
                 app/workflows/clear_test.cc
                 app/workflows/suspects_test.cc app/report/foxglove_test.cc)
target_link_libraries(gui_tests PRIVATE binpick_cli nlohmann_json::nlohmann_json)
target_compile_definitions(gui_tests PRIVATE BINPICK_EXE="$<TARGET_FILE:binpick>")
add_dependencies(gui_tests binpick)
binpick_add_test(app_tests POSTGRES app/cli/shared_stores_test.cc app/cli/cli_test.cc
                 app/cli/failures_cli_test.cc app/cli/pick_cli_test.cc app/cli/postgres_cli_test.cc
                 app/cli/sim_cli_test.cc app/cli/store_cli_test.cc app/cli/render_cli_test.cc
                 app/cli/cell_cli_test.cc app/cli/learn_cli_test.cc app/cli/clear_cli_test.cc
                 app/cli/part_cli_test.cc app/cli/export_cli_test.cc)
target_link_libraries(app_tests PRIVATE nlohmann_json::nlohmann_json SQLite::SQLite3 binpick_render)
target_compile_definitions(app_tests PRIVATE BINPICK_EXE="$<TARGET_FILE:binpick>"
  BINPICK_TEST_FIXTURE_DIR="${CMAKE_BINARY_DIR}/test-fixtures"
  BINPICK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  BINPICK_PROJECT_VERSION="${PROJECT_VERSION}"
  BINPICK_PYTHON="/usr/bin/python3"
  BINPICK_RECORDED_CELL="${PROJECT_SOURCE_DIR}/app/cell_rpc/python/recorded_cell.py"
  BINPICK_PYTHON_STUBS="${PROJECT_BINARY_DIR}/gen/python"
  BINPICK_INTEROP_DIR="${CMAKE_BINARY_DIR}/interop")
# The independent readers of what binpick writes (Foxglove's @mcap/core), copied into the build
# with their lock file; scripts/test.sh installs them there (npm ci). binpick never uses them.
foreach(f package.json package-lock.json read_mcap.mjs write_mcap.mjs write_ros2_bag.mjs)
  configure_file(interop/${f} ${CMAKE_BINARY_DIR}/interop/${f} COPYONLY)
endforeach()
add_dependencies(app_tests binpick binpick_cell_python)
find_package(gRPC CONFIG REQUIRED)
binpick_add_test(cell_rpc_tests app/cell_rpc/messages_test.cc app/cell_rpc/grpc_cell_test.cc)
target_link_libraries(cell_rpc_tests PRIVATE binpick_cell_rpc gRPC::grpc++)

# Fault injection into the store (scripts/store-faults.sh): the shim that makes the store's
# I/O fail at random under libfiu's POSIX wrappers (Debian libfiu-dev, fiu-utils), and the
# run of collect, relabel, copy and train under it on SQLite and PostgreSQL.
find_library(BINPICK_FIU_LIB fiu)
find_path(BINPICK_FIU_INCLUDE fiu-control.h)
if(BINPICK_FIU_LIB AND BINPICK_FIU_INCLUDE AND EXISTS /usr/lib/fiu/fiu_posix_preload.so)
  add_library(binpick_fault_shim SHARED faults/fault_shim.cc)
  target_include_directories(binpick_fault_shim PRIVATE ${BINPICK_FIU_INCLUDE})
  target_link_libraries(binpick_fault_shim PRIVATE ${BINPICK_FIU_LIB} ${CMAKE_DL_LIBS})
  set_target_properties(binpick_fault_shim PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  binpick_set_warnings(binpick_fault_shim)
  add_dependencies(binpick_fault_shim binpick)
  add_test(NAME store_faults
           COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/store-faults.sh ${CMAKE_BINARY_DIR}
                   ${CMAKE_BINARY_DIR}/test-fixtures/store-faults 3 0.02 ${BINPICK_TEST_PG_URL})
  set_tests_properties(store_faults PROPERTIES FIXTURES_REQUIRED postgres TIMEOUT 1800
                       ENVIRONMENT_MODIFICATION "${BINPICK_TEST_VIEW_CACHE}")
else()
  message(WARNING "libfiu (libfiu-dev, fiu-utils) not found: the store's fault-injection test is not built")
endif()
# scripts/bop_metrics.py and binpick bop-eval (MSSD and MSPD average recall of a BOP results
# file), two implementations of the definition, on analytic cases
add_test(NAME bop_metrics COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/interop/bop_metrics_test.py
         $<TARGET_FILE:binpick>)
