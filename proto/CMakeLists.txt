# The API contract as a C++ library: messages (protobuf) and service stubs (gRPC).
# grpc/health/v1/health.proto is the standard health-checking protocol, copied
# unchanged from grpc-proto so that clients need nothing but this folder.
find_package(Protobuf REQUIRED)  # CMake's module; Debian ships no protobuf-config.cmake
find_package(gRPC CONFIG REQUIRED)

set(R3PM_PROTO_FILES r3pm/v1/registration.proto grpc/health/v1/health.proto)
add_library(r3pm_proto STATIC ${R3PM_PROTO_FILES})
target_link_libraries(r3pm_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
# Generated code is not ours to keep warning-free: its headers come in as SYSTEM.
target_include_directories(r3pm_proto SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_include_directories(r3pm_proto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
set_target_properties(r3pm_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

# No APPEND_PATH here: with the .proto files named relative to this folder (the
# import root), CMake 3.25 then writes build/proto/r3pm/v1/registration.pb.h, the
# path the includes use; APPEND_PATH would flatten it to build/proto/.
protobuf_generate(TARGET r3pm_proto LANGUAGE cpp
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET r3pm_proto LANGUAGE grpc
                  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
