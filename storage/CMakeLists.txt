# binpick_storage: files, formats and the trial store on SQLite or PostgreSQL. Depends on core.
find_package(PCL 1.13 REQUIRED COMPONENTS common io)
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel FiltersCore IOGeometry IOPLY)
find_package(nlohmann_json REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
# Debian's split OpenCV packages (libopencv-core-dev, libopencv-imgcodecs-dev) ship no CMake
# config; the libraries and headers are found directly
find_path(BINPICK_OPENCV_INCLUDE opencv2/imgcodecs.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(BINPICK_OPENCV_CORE opencv_core REQUIRED)
find_library(BINPICK_OPENCV_IMGCODECS opencv_imgcodecs REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)

add_library(binpick_storage
  cloud_io.cc
  codecs.cc
  file_io.cc
  formats.cc
  mesh_io.cc
  postgres.cc
  sqlite.cc
  store.cc
  store_copy.cc
  store_jobs.cc
  store_open.cc
  store_trials.cc
)
target_include_directories(binpick_storage PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(binpick_storage SYSTEM PRIVATE ${PCL_INCLUDE_DIRS} ${BINPICK_OPENCV_INCLUDE})
target_link_libraries(binpick_storage
  PUBLIC binpick_core
  PRIVATE ${PCL_LIBRARIES} nlohmann_json::nlohmann_json SQLite::SQLite3 PkgConfig::LIBPQ ${BINPICK_OPENCV_IMGCODECS} ${BINPICK_OPENCV_CORE} OpenSSL::Crypto PNG::PNG ZLIB::ZLIB
          VTK::CommonCore VTK::CommonDataModel VTK::FiltersCore VTK::IOGeometry VTK::IOPLY)
binpick_set_warnings(binpick_storage)
