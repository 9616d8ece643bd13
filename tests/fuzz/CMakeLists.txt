# Fuzz targets: each takes bytes and feeds one parser or check of what a client or
# a file can send. With the fuzz preset (clang, R3PM_FUZZ) they are libFuzzer
# executables that scripts/fuzz.sh runs; in every other build they are linked
# with replay_main.cpp and replay the committed corpora (corpus/<target>) as
# tests, under ASan + UBSan in the asan preset.
if(R3PM_FUZZ AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "R3PM_FUZZ needs clang (use the fuzz preset)")
endif()

function(r3pm_fuzzer name source)
  add_executable(${name} ${source})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/core/src/io)
  target_link_libraries(${name} PRIVATE r3pm_flags ${ARGN})
  if(R3PM_FUZZ)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  else()
    target_sources(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cpp)
    add_test(NAME fuzz_replay.${name} COMMAND ${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    set_tests_properties(fuzz_replay.${name} PROPERTIES TIMEOUT 300 LABELS "fuzz;quick")
  endif()
endfunction()

# One target per file reader, from one source.
foreach(_reader Ply Pcd TextCloud Stl Obj Off)
  string(TOLOWER ${_reader} _lower)
  r3pm_fuzzer(fuzz_read_${_lower} reader_fuzzer.cpp r3pm_io)
  target_compile_definitions(fuzz_read_${_lower} PRIVATE R3PM_FUZZ_READER=Read${_reader}Bytes)
endforeach()
r3pm_fuzzer(fuzz_weights weights_fuzzer.cpp r3pm_net)
if(TARGET r3pm_server)
  r3pm_fuzzer(fuzz_scan_assembler scan_assembler_fuzzer.cpp r3pm_server)
  r3pm_fuzzer(fuzz_request_options request_options_fuzzer.cpp r3pm_server)
endif()
