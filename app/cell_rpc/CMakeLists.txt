# binpick_cell_rpc: the cell protocol (binpick_cell.proto) over gRPC, client and server.
# Depends on core only; gRPC and protobuf types stay in its .cc files and messages.h.
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_program(BINPICK_GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)
find_program(BINPICK_GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)

set(proto ${CMAKE_CURRENT_SOURCE_DIR}/binpick_cell.proto)
set(gen ${PROJECT_BINARY_DIR}/gen/app/cell_rpc)
set(gen_sources ${gen}/binpick_cell.pb.cc ${gen}/binpick_cell.grpc.pb.cc)
add_custom_command(
  OUTPUT ${gen_sources} ${gen}/binpick_cell.pb.h ${gen}/binpick_cell.grpc.pb.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen}
  COMMAND protobuf::protoc --proto_path=${PROJECT_SOURCE_DIR} --cpp_out=${PROJECT_BINARY_DIR}/gen
          --grpc_out=${PROJECT_BINARY_DIR}/gen --plugin=protoc-gen-grpc=${BINPICK_GRPC_CPP_PLUGIN}
          ${proto}
  DEPENDS ${proto}
  COMMENT "protoc: the cell protocol (C++)")
# the Python stubs the template server (python/recorded_cell.py) imports
set(pygen ${PROJECT_BINARY_DIR}/gen/python)
add_custom_command(
  OUTPUT ${pygen}/binpick_cell_pb2.py ${pygen}/binpick_cell_pb2_grpc.py
  COMMAND ${CMAKE_COMMAND} -E make_directory ${pygen}
  COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --python_out=${pygen}
          --grpc_out=${pygen} --plugin=protoc-gen-grpc=${BINPICK_GRPC_PYTHON_PLUGIN} ${proto}
  DEPENDS ${proto}
  COMMENT "protoc: the cell protocol (Python)")
add_custom_target(binpick_cell_python ALL DEPENDS ${pygen}/binpick_cell_pb2.py ${pygen}/binpick_cell_pb2_grpc.py)

add_library(binpick_cell_rpc STATIC
  ${gen_sources}
  cell_server.cc
  grpc_cell.cc
  messages.cc
)
target_include_directories(binpick_cell_rpc PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(binpick_cell_rpc SYSTEM PUBLIC ${PROJECT_BINARY_DIR}/gen)
target_link_libraries(binpick_cell_rpc PUBLIC binpick_core PRIVATE gRPC::grpc++ protobuf::libprotobuf)
# generated code is not ours to warn about
set_source_files_properties(${gen_sources} PROPERTIES COMPILE_OPTIONS "-w")
binpick_set_warnings(binpick_cell_rpc)
