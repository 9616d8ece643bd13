# Benchmarks: r3pm-bench (accuracy and speed against the baselines on the
# protocols of ARCHITECTURE §6) and the Google Benchmark micro-benchmarks.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/micro/CMakeLists.txt)
  add_subdirectory(micro)
endif()
