# binpick_storage: files and formats (and, with the store issue, SQLite). Depends on core.
find_package(PCL 1.13 REQUIRED COMPONENTS common io)
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel FiltersCore IOGeometry IOPLY)
find_package(nlohmann_json REQUIRED)

add_library(binpick_storage
  cloud_io.cc
  file_io.cc
  formats.cc
  mesh_io.cc
)
target_include_directories(binpick_storage PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(binpick_storage SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(binpick_storage
  PUBLIC binpick_core
  PRIVATE ${PCL_LIBRARIES} nlohmann_json::nlohmann_json
          VTK::CommonCore VTK::CommonDataModel VTK::FiltersCore VTK::IOGeometry VTK::IOPLY)
binpick_set_warnings(binpick_storage)
