# Python stubs for the example client, generated into the build tree (never
# committed) with Debian's grpc tools; tests put this folder on PYTHONPATH.
find_program(R3PM_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(R3PM_SYSTEM_PYTHON)
  execute_process(COMMAND ${R3PM_SYSTEM_PYTHON} -c "import grpc, grpc_tools.protoc"
                  RESULT_VARIABLE _no_grpc_tools OUTPUT_QUIET ERROR_QUIET)
endif()
if(NOT R3PM_SYSTEM_PYTHON OR _no_grpc_tools)
  message(STATUS "Python client: /usr/bin/python3 with grpc_tools not found; stubs not generated")
  return()
endif()

set(R3PM_PYTHON_STUB_DIR ${CMAKE_CURRENT_BINARY_DIR}/stubs CACHE INTERNAL "")
set(_stubs ${R3PM_PYTHON_STUB_DIR}/r3pm/v1/registration_pb2.py
           ${R3PM_PYTHON_STUB_DIR}/r3pm/v1/registration_pb2_grpc.py)
add_custom_command(
  OUTPUT ${_stubs}
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/generate_stubs.sh ${R3PM_PYTHON_STUB_DIR}
  DEPENDS ${CMAKE_SOURCE_DIR}/proto/r3pm/v1/registration.proto
          ${CMAKE_CURRENT_SOURCE_DIR}/generate_stubs.sh
  COMMENT "Generating the Python stubs of r3pm.v1")
add_custom_target(r3pm_python_stubs ALL DEPENDS ${_stubs})
