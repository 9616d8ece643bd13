find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

# Sanitized builds (asan preset) run the same tests 3-4 times slower: every limit
# below is scaled by r3pm_scale_test_timeouts() at the end of each test folder.
function(r3pm_scale_test_timeouts)
  if(NOT R3PM_SANITIZE)
    return()
  endif()
  get_property(_tests DIRECTORY PROPERTY TESTS)
  foreach(_t ${_tests})
    get_test_property(${_t} TIMEOUT _timeout)
    if(_timeout)
      math(EXPR _timeout "${_timeout} * 4")
      set_tests_properties(${_t} PROPERTIES TIMEOUT ${_timeout})
    endif()
  endforeach()
endfunction()
if(R3PM_SANITIZE)
  set(R3PM_GTEST_TIMEOUT 1200)
else()
  set(R3PM_GTEST_TIMEOUT 300)
endif()

# One test executable per core area, so each builds and runs on its own.
function(r3pm_test name folder)
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  if(NOT _srcs)
    return()
  endif()
  add_executable(${name} ${_srcs})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE r3pm_flags GTest::gtest GTest::gmock GTest::gtest_main ${ARGN})
  target_compile_definitions(${name} PRIVATE
    R3PM_SOURCE_DIR="${R3PM_SOURCE_DIR}"
    R3PM_DEFAULT_MODEL="${R3PM_DEFAULT_MODEL}"
    R3PM_DEFAULT_CAD_DIR="${R3PM_DEFAULT_CAD_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT ${R3PM_GTEST_TIMEOUT})
endfunction()

r3pm_test(test_io io r3pm_io)
r3pm_test(test_geometry geometry r3pm_geometry)
r3pm_test(test_metrics metrics r3pm_metrics)
r3pm_test(test_net net r3pm_net)
r3pm_test(test_refine refine r3pm_refine r3pm_synth)
# The search adapter's test compares it with PCL's own search, so it sees PCL.
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search)
target_include_directories(test_refine SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_include_directories(test_refine PRIVATE ${R3PM_SOURCE_DIR}/core/src/refine)
target_compile_definitions(test_refine PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(test_refine PRIVATE ${PCL_LIBRARIES})
r3pm_test(test_synth synth r3pm_synth r3pm_metrics r3pm_inspection)
r3pm_test(test_pipeline pipeline r3pm_core)
r3pm_test(test_hypotheses hypotheses r3pm_core)
r3pm_test(test_inspection inspection r3pm_core)
if(TARGET r3pm_report)
  r3pm_test(test_report report r3pm_report r3pm_synth PkgConfig::CAIRO)
endif()
if(TARGET r3pm_train)
  r3pm_test(test_train train r3pm_train)
  if(TARGET r3pm)
    add_test(NAME train.cli COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/train/train_cli_test.py
                                    $<TARGET_FILE:r3pm-train> $<TARGET_FILE:r3pm>)
    set_tests_properties(train.cli PROPERTIES TIMEOUT 600)
  endif()
endif()
if(TARGET r3pm)
  file(GLOB _cli_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cmake)
  foreach(_t ${_cli_tests})
    include(${_t})
  endforeach()
endif()
if(R3PM_PYTHON_STUB_DIR)
  add_test(NAME client.python_backoff
           COMMAND ${R3PM_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/client/python_client_test.py
                   ${R3PM_PYTHON_STUB_DIR} ${R3PM_SOURCE_DIR}/client/python)
  set_tests_properties(client.python_backoff PROPERTIES TIMEOUT 60)
endif()
# The clients as users install them, against the real server: the Python package
# in a fresh venv, the Node.js package from npm.
include(${CMAKE_CURRENT_SOURCE_DIR}/client/python_package_tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/client/node_client_tests.cmake)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server/CMakeLists.txt AND TARGET r3pm-server)
  add_subdirectory(server)
endif()
if(TARGET r3pm_bench)
  r3pm_test(test_bench bench r3pm_bench)
  # The harness end to end: a tiny P2 run writes the report files; bad arguments fail clearly.
  add_test(NAME bench.r3pm_bench_smoke
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_smoke.py $<TARGET_FILE:r3pm-bench>
                   ${R3PM_SOURCE_DIR})
  set_tests_properties(bench.r3pm_bench_smoke PROPERTIES TIMEOUT 300 LABELS "bench")
endif()
if(TARGET r3pm-micro)
  # Smoke: the micro-benchmarks start, load the shipped model and run one fast case.
  add_test(NAME bench.micro_smoke
           COMMAND r3pm-micro "--benchmark_filter=^(phi_forward|kabsch)/N:256$"
                   --benchmark_min_time=0.01)
  set_tests_properties(bench.micro_smoke PROPERTIES TIMEOUT 120 LABELS "bench;quick")
endif()
# Deployment files: dashboard vs exported metrics, compose vs Prometheus, manifests.
include(${CMAKE_CURRENT_SOURCE_DIR}/deploy/deploy_tests.cmake)
r3pm_scale_test_timeouts()
