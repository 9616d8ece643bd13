# Benchmarks: r3pm-bench (accuracy and speed against the baselines on the
# protocols of ARCHITECTURE §6) and the Google Benchmark micro-benchmarks.

# The harness as a library, so the tests check the same protocol and scoring code.
# fpfh_ransac.cpp is its only PCL translation unit, open3d_baselines.cpp its only
# Open3D one (the bench alone uses Open3D: core, server and CLI do not).
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search registration features sample_consensus)
# GLOBAL: its target names itself in a link option that test_bench evaluates too.
# No version asked: its version file accepts only an exact match.
find_package(Open3D QUIET GLOBAL)
if(NOT Open3D_FOUND OR Open3D_VERSION VERSION_LESS 0.16)
  message(FATAL_ERROR "r3pm-bench needs Open3D 0.16 (libopen3d-dev, which scripts/install-deps.sh installs); "
                      "-DR3PM_BUILD_BENCH=OFF builds without the bench")
endif()
# Only libgomp, for omp_set_num_threads around Open3D's calls: no -fopenmp, which
# would turn on Eigen's own OpenMP in the bench's other code.
find_package(OpenMP REQUIRED COMPONENTS CXX)
add_library(r3pm_bench STATIC protocol_pairs.cpp p3_manifest.cpp methods.cpp fpfh_ransac.cpp open3d_baselines.cpp
                       scoring.cpp report.cpp identification.cpp inspection_check.cpp)
target_include_directories(r3pm_bench PUBLIC ${CMAKE_SOURCE_DIR})
target_include_directories(r3pm_bench SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(r3pm_bench PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(r3pm_bench PUBLIC r3pm_core nlohmann_json::nlohmann_json PRIVATE r3pm_flags ${PCL_LIBRARIES}
                                                                                  Open3D::Open3D ${OpenMP_CXX_LIBRARIES})
set_source_files_properties(fpfh_ransac.cpp PROPERTIES COMPILE_OPTIONS "-Wno-array-bounds;-Wno-maybe-uninitialized"
                            # PCL's precompiled FPFH (baseline x86-64, 16-byte Eigen alignment)
                            # would allocate members this TU (AVX, 32 bytes) frees: instantiate here.
                            COMPILE_DEFINITIONS PCL_NO_PRECOMPILE)

add_executable(r3pm-bench main.cpp)
target_link_libraries(r3pm-bench PRIVATE r3pm_flags r3pm_bench r3pm_cli_flags CLI11::CLI11)
install(TARGETS r3pm-bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/micro/CMakeLists.txt)
  add_subdirectory(micro)
endif()
