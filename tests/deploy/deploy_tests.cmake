# Deployment files (deploy/): offline checks, no build target or network needed.
# deploy.schema is skipped (exit 77) where yamllint, node or deploy/tools'
# npm packages (deploy/validate.sh --install) are missing; deploy.nginx runs
# `nginx -t` on the config only where nginx is installed.
foreach(_case dashboard prometheus manifests schema nginx)
  add_test(NAME deploy.${_case}
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_LIST_DIR}/deploy_test.py ${R3PM_SOURCE_DIR} ${_case})
  set_tests_properties(deploy.${_case} PROPERTIES TIMEOUT 120 LABELS "deploy;quick" SKIP_RETURN_CODE 77)
endforeach()
# The dashboard's PromQL against a real Prometheus scraping two servers; skipped
# (77) unless a `prometheus` binary is on PATH (Debian package prometheus).
if(TARGET r3pm-server AND TARGET r3pm-client)
  add_test(NAME deploy.dashboard_queries
           COMMAND ${R3PM_SOURCE_DIR}/deploy/compose/test-dashboard-queries.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(deploy.dashboard_queries PROPERTIES TIMEOUT 300 LABELS "deploy" SKIP_RETURN_CODE 77)
endif()
# The install layout (relocatable, data found beside the binaries) and the .deb's
# metadata; the container install of the package is deploy/test-package.sh.
if(TARGET r3pm-server AND TARGET r3pm-client AND TARGET r3pm)
  add_test(NAME deploy.install_and_package
           COMMAND ${CMAKE_CURRENT_LIST_DIR}/install_test.sh ${CMAKE_BINARY_DIR} ${R3PM_SOURCE_DIR}
                   "${R3PM_SANITIZE}")
  set_tests_properties(deploy.install_and_package PROPERTIES TIMEOUT 300 LABELS "deploy")
endif()
