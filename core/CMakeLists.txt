# r3pm_core is a set of small static libraries, one per concept folder, so that a
# change in one stage recompiles only that stage; PCL headers stay inside r3pm_refine.
function(r3pm_core_library name folder)
  file(GLOB_RECURSE _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/${folder}/*.cpp)
  add_library(${name} STATIC ${_srcs})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(${name} PRIVATE r3pm_flags PUBLIC r3pm_arch)
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

r3pm_core_library(r3pm_common common)
target_link_libraries(r3pm_common PUBLIC Eigen3::Eigen Threads::Threads spdlog::spdlog)

r3pm_core_library(r3pm_io io)
target_link_libraries(r3pm_io PUBLIC r3pm_common PRIVATE ZLIB::ZLIB)

r3pm_core_library(r3pm_geometry geometry)
target_link_libraries(r3pm_geometry PUBLIC r3pm_common)

r3pm_core_library(r3pm_metrics metrics)
target_link_libraries(r3pm_metrics PUBLIC r3pm_geometry)

r3pm_core_library(r3pm_net net)
target_link_libraries(r3pm_net PUBLIC r3pm_common r3pm_geometry PRIVATE r3pm_metrics nlohmann_json::nlohmann_json)

r3pm_core_library(r3pm_synth synth)
target_link_libraries(r3pm_synth PUBLIC r3pm_common r3pm_geometry r3pm_io)

# The only library that sees PCL. PCL's own includes come as SYSTEM so that its
# warnings do not fail our -Werror build.
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search registration features filters sample_consensus)
r3pm_core_library(r3pm_refine refine)
target_include_directories(r3pm_refine SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(r3pm_refine PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(r3pm_refine PUBLIC r3pm_common r3pm_geometry PRIVATE ${PCL_LIBRARIES})
# GCC 12 false positives in Eigen code inlined into PCL's registration templates:
# -Warray-bounds in Eigen's umeyama on every target (the fixed-size 3x3 blocks of a
# dynamic matrix), and on AVX-512 targets the '__Y' one (root CMakeLists.txt).
set_source_files_properties(src/refine/pcl_registration.cpp PROPERTIES COMPILE_OPTIONS "-Wno-array-bounds")
r3pm_silence_gcc_avx512_false_positive(src/refine/pcl_registration.cpp)

# Eigen's AVX-512 GEMM and packet code inlined here: GCC 12's '__Y' false positive
# (root CMakeLists.txt).
r3pm_silence_gcc_avx512_false_positive(
  src/geometry/face_orientations.cpp src/geometry/point_pair_votes.cpp src/geometry/sampling.cpp src/geometry/self_symmetry.cpp src/geometry/shape_signature.cpp
  src/net/affinity.cpp
  src/net/context_hypotheses.cpp src/net/correspondences.cpp src/net/layers.cpp src/net/kabsch.cpp
  src/net/local_context.cpp src/net/param_net.cpp src/net/phi.cpp src/net/sinkhorn.cpp
  src/pipeline/cad_library.cpp)

# Step 4, hypotheses -> verification. It reads the CadModel struct of pipeline/
# (header only) and is linked into r3pm_pipeline.
r3pm_core_library(r3pm_hypotheses hypotheses)
target_link_libraries(r3pm_hypotheses PUBLIC r3pm_common r3pm_geometry r3pm_metrics r3pm_net r3pm_refine)

# Step 7, inspection: deviation to the CAD surface through Embree's BVH (the only
# library that sees Embree).
find_package(embree 3 REQUIRED)
r3pm_core_library(r3pm_inspection inspection)
target_link_libraries(r3pm_inspection PUBLIC r3pm_common r3pm_geometry PRIVATE embree)

r3pm_core_library(r3pm_pipeline pipeline)
target_link_libraries(r3pm_pipeline PUBLIC r3pm_common r3pm_io r3pm_geometry r3pm_metrics r3pm_net r3pm_refine
                                           r3pm_hypotheses r3pm_inspection)

add_library(r3pm_core INTERFACE)
target_link_libraries(r3pm_core INTERFACE r3pm_pipeline r3pm_synth)
