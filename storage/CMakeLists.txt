# binpick_storage: files, formats and the trial store on SQLite or PostgreSQL. Depends on core.
find_package(PCL 1.13 REQUIRED COMPONENTS common io)
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel FiltersCore IOGeometry)
find_package(nlohmann_json REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(ZLIB REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)

add_library(binpick_storage
  candidate_pack.cc
  mcap.cc
  mcap_frames.cc
  mcap_read.cc
  cloud_io.cc
  codecs.cc
  file_checks.cc
  formats.cc
  import_meta.cc
  mesh_io.cc
  ply_mesh.cc
  postgres.cc
  sqlite.cc
  store.cc
  store_copy.cc
  store_bins.cc
  store_candidates.cc
  store_jobs.cc
  store_open.cc
  store_trials.cc
)
target_include_directories(binpick_storage PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(binpick_storage SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(binpick_storage
  PUBLIC binpick_core
  PRIVATE ${PCL_LIBRARIES} nlohmann_json::nlohmann_json SQLite::SQLite3 PkgConfig::LIBPQ OpenSSL::Crypto ZLIB::ZLIB PkgConfig::ZSTD
          VTK::CommonCore VTK::CommonDataModel VTK::FiltersCore VTK::IOGeometry)
binpick_set_warnings(binpick_storage)
