# The offline CLI, run as a user would (tests/cli/cli_test.py).
foreach(_case register_json refine_from_guess bad_input sample_and_info depth_camera_frame batch)
  add_test(NAME cli.${_case}
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.py $<TARGET_FILE:r3pm> ${R3PM_SOURCE_DIR} ${_case})
  set_tests_properties(cli.${_case} PROPERTIES TIMEOUT 300)
endforeach()
