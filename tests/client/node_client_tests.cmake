# The Node.js client (client/node) against the real server: npm ci into the build
# tree (never the source tree), two servers on free ports, node's own test runner.
# Skipped (77) where node or npm is missing, node is older than 18, or npm ci
# cannot reach the registry.
if(TARGET r3pm-server)
  add_test(NAME client.node
           COMMAND /usr/bin/env bash ${CMAKE_CURRENT_LIST_DIR}/node_client_test.sh
                   $<TARGET_FILE:r3pm-server> ${R3PM_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/client
                   ${R3PM_DEFAULT_CAD_DIR} ${R3PM_DEFAULT_MODEL})
  set_tests_properties(client.node PROPERTIES TIMEOUT 180 LABELS "client" SKIP_RETURN_CODE 77)
endif()
