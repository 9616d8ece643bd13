# The Python client as a user installs it: client/python/stage_package.py lays it
# out with its stubs, pip installs it into a fresh venv over Debian's grpcio,
# protobuf and numpy, and the venv's python registers through a real r3pm-server.
# Skipped (77) where /usr/bin/python3 lacks venv, pip, setuptools, wheel or grpc_tools.
if(TARGET r3pm-server)
  add_test(NAME client.python_package
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_LIST_DIR}/python_package_test.py
                   $<TARGET_FILE:r3pm-server> ${R3PM_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/client/python_package)
  set_tests_properties(client.python_package PROPERTIES TIMEOUT 300 LABELS "client" SKIP_RETURN_CODE 77)
endif()
