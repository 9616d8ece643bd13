# Deployment files (deploy/): offline checks, no build target or network needed.
# deploy.schema is skipped (exit 77) where yamllint, node or deploy/tools'
# npm packages (deploy/validate.sh --install) are missing.
foreach(_case dashboard prometheus manifests schema)
  add_test(NAME deploy.${_case}
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_LIST_DIR}/deploy_test.py ${R3PM_SOURCE_DIR} ${_case})
  set_tests_properties(deploy.${_case} PROPERTIES TIMEOUT 120 LABELS "deploy;quick" SKIP_RETURN_CODE 77)
endforeach()
