# The Python client, built into the build tree (nothing generated is committed),
# with Debian's grpc tools:
# - stubs/: the stubs as the top-level package r3pm.v1; tests put this folder on
#   PYTHONPATH beside client/python, whose r3pm_client then uses them.
# - package/: the installable package (stage_package.py), its own stubs inside
#   (r3pm_client/_proto): pip install --no-deps --no-build-isolation <package/>.
# - dist/: its wheel, with the target r3pm_python_wheel (not built by default).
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

set(R3PM_PYTHON_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/package CACHE INTERNAL "")
file(GLOB _package_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/r3pm_client/*.py)
set(_package_stubs ${R3PM_PYTHON_PACKAGE_DIR}/r3pm_client/_proto/registration_pb2.py
                   ${R3PM_PYTHON_PACKAGE_DIR}/r3pm_client/_proto/registration_pb2_grpc.py)
add_custom_command(
  OUTPUT ${_package_stubs}
  COMMAND ${R3PM_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/stage_package.py ${R3PM_PYTHON_PACKAGE_DIR}
          --proto-dir ${CMAKE_SOURCE_DIR}/proto
  DEPENDS ${CMAKE_SOURCE_DIR}/proto/r3pm/v1/registration.proto
          ${CMAKE_CURRENT_SOURCE_DIR}/stage_package.py
          ${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml
          ${CMAKE_CURRENT_SOURCE_DIR}/setup.py
          ${CMAKE_CURRENT_SOURCE_DIR}/README.md
          ${CMAKE_CURRENT_SOURCE_DIR}/r3pm_client/py.typed
          ${CMAKE_CURRENT_SOURCE_DIR}/r3pm_client/_proto/__init__.py
          ${_package_sources}
  COMMENT "Laying out the Python package r3pm_client with its stubs")
add_custom_target(r3pm_python_package ALL DEPENDS ${_package_stubs})

add_custom_target(r3pm_python_wheel
  COMMAND ${R3PM_SYSTEM_PYTHON} -m pip wheel --no-deps --no-build-isolation --no-index
          --disable-pip-version-check -w ${CMAKE_CURRENT_BINARY_DIR}/dist ${R3PM_PYTHON_PACKAGE_DIR}
  COMMENT "Building the wheel of r3pm_client into ${CMAKE_CURRENT_BINARY_DIR}/dist")
add_dependencies(r3pm_python_wheel r3pm_python_package)
