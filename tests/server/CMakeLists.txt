# Integration tests of the gRPC service: real servers on loopback (in-process and
# the r3pm-server binary), the C++ and Python clients as subprocesses, no mocks.
# One ctest entry for the whole executable: the servers (and their ~2 s Prometheus
# Exposer teardown) are shared by all tests instead of started per test.
file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(test_server ${_srcs})
target_include_directories(test_server PRIVATE ${CMAKE_SOURCE_DIR}/tests ${CMAKE_SOURCE_DIR})
target_link_libraries(test_server PRIVATE r3pm_flags r3pm_server r3pm_client r3pm_core
                      nlohmann_json::nlohmann_json GTest::gtest GTest::gmock GTest::gtest_main)
set(_python "")
if(R3PM_PYTHON_STUB_DIR)
  set(_python ${R3PM_SYSTEM_PYTHON})
  add_dependencies(test_server r3pm_python_stubs)
endif()
add_dependencies(test_server r3pm-server r3pm-client)

# The reflection service's stubs are compiled into libgrpc++_reflection already;
# only their headers are generated here, from the same file at the same virtual
# path (src/proto/...), so that the headers name the library's symbols.
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
set(_reflection_proto /usr/share/grpc-proto/grpc/reflection/v1alpha/reflection.proto)
if(EXISTS ${_reflection_proto})
  set(_root ${CMAKE_CURRENT_BINARY_DIR}/reflection)
  set(_virtual src/proto/grpc/reflection/v1alpha/reflection)
  configure_file(${_reflection_proto} ${_root}/${_virtual}.proto COPYONLY)
  add_custom_command(
    OUTPUT ${_root}/${_virtual}.pb.h ${_root}/${_virtual}.grpc.pb.h
    COMMAND protobuf::protoc -I ${_root} --cpp_out ${_root} --grpc_out ${_root}
            --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin> ${_virtual}.proto
    DEPENDS ${_root}/${_virtual}.proto
    COMMENT "Generating the reflection service's headers")
  add_custom_target(r3pm_test_reflection_headers
                    DEPENDS ${_root}/${_virtual}.pb.h ${_root}/${_virtual}.grpc.pb.h)
  add_dependencies(test_server r3pm_test_reflection_headers)
  target_include_directories(test_server SYSTEM PRIVATE ${_root})
  target_link_libraries(test_server PRIVATE gRPC::grpc++_reflection)
  target_compile_definitions(test_server PRIVATE R3PM_TEST_REFLECTION=1)
endif()
target_compile_definitions(test_server PRIVATE
  R3PM_SERVER_BINARY="$<TARGET_FILE:r3pm-server>"
  R3PM_CLIENT_BINARY="$<TARGET_FILE:r3pm-client>"
  R3PM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  R3PM_PYTHON="${_python}"
  R3PM_PYTHON_PATH="${R3PM_PYTHON_STUB_DIR}:${CMAKE_SOURCE_DIR}/client/python")
add_test(NAME test_server COMMAND test_server)
set_tests_properties(test_server PROPERTIES TIMEOUT 240 LABELS server)

# The request suites once more against the r3pm-server binary (a child process
# with the in-process server's settings as flags): every bad input of the
# matrix, the limits, identification and inspection, as operators run it.
set(_binary_suites errors_test.cpp upload_limits_test.cpp identification_test.cpp inspection_test.cpp
                   registration_test.cpp test_world.cpp process.cpp)
list(TRANSFORM _binary_suites PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
add_executable(test_server_binary ${_binary_suites})
get_target_property(_includes test_server INCLUDE_DIRECTORIES)
get_target_property(_links test_server LINK_LIBRARIES)
get_target_property(_definitions test_server COMPILE_DEFINITIONS)
target_include_directories(test_server_binary PRIVATE ${_includes})
target_link_libraries(test_server_binary PRIVATE ${_links})
target_compile_definitions(test_server_binary PRIVATE ${_definitions} R3PM_TEST_SERVER_BINARY_MODE=1)
add_dependencies(test_server_binary r3pm-server r3pm-client)
if(TARGET r3pm_test_reflection_headers)
  add_dependencies(test_server_binary r3pm_test_reflection_headers)
  target_include_directories(test_server_binary SYSTEM PRIVATE ${_root})
endif()
if(R3PM_PYTHON_STUB_DIR)
  add_dependencies(test_server_binary r3pm_python_stubs)
endif()
add_test(NAME test_server_binary COMMAND test_server_binary)
set_tests_properties(test_server_binary PROPERTIES TIMEOUT 240 LABELS server)
r3pm_scale_test_timeouts()
