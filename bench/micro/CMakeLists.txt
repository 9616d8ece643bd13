# r3pm-micro: Google Benchmark timings of each pipeline stage at N = 256..2048,
# with the network stages' GFLOP/s next to this machine's measured SGEMM peak.
find_package(benchmark CONFIG REQUIRED)
file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(r3pm-micro ${_srcs})
target_link_libraries(r3pm-micro PRIVATE r3pm_flags r3pm_core benchmark::benchmark)
# The shipped model, CAD library and sample scan, found from the source tree so
# the binary runs from any directory.
target_compile_definitions(r3pm-micro PRIVATE
  R3PM_MICRO_MODEL="${R3PM_DEFAULT_MODEL}"
  R3PM_MICRO_CAD_DIR="${R3PM_DEFAULT_CAD_DIR}"
  R3PM_MICRO_SCAN="${R3PM_SOURCE_DIR}/models/samples/angle_bracket_scan.ply")
