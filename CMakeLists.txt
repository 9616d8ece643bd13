cmake_minimum_required(VERSION 3.25)
# C is needed: PCL's VTK targets pull in MPI::MPI_C.
project(r3pm VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(R3PM_NATIVE "Optimise for this machine's CPU (-march=native); off for portable images" ON)
option(R3PM_WERROR "Treat warnings as errors (CI)" OFF)
option(R3PM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(R3PM_BUILD_SERVER "Build the gRPC server and clients" ON)
option(R3PM_BUILD_BENCH "Build benchmarks" ON)
option(R3PM_BUILD_TRAINER "Build the libtorch trainer when libtorch is installed" ON)
option(R3PM_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; the fuzz preset)" OFF)
set(R3PM_MARCH "" CACHE STRING "Explicit -march value (e.g. x86-64-v3); overrides R3PM_NATIVE")
set(R3PM_SANITIZE "" CACHE STRING "Sanitizers, e.g. address,undefined")

# Flags for our own targets only (third-party headers are included as SYSTEM).
add_library(r3pm_flags INTERFACE)
target_compile_options(r3pm_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)
if(R3PM_WERROR)
  target_compile_options(r3pm_flags INTERFACE -Werror)
endif()
# The target CPU is part of the ABI (Eigen's vector alignment differs between
# -march levels), so it travels with every core library to whoever links it.
add_library(r3pm_arch INTERFACE)
if(R3PM_MARCH)
  target_compile_options(r3pm_arch INTERFACE -march=${R3PM_MARCH})
elseif(R3PM_NATIVE)
  target_compile_options(r3pm_arch INTERFACE -march=native)
endif()
target_link_libraries(r3pm_flags INTERFACE r3pm_arch)
# Whether the chosen target has AVX-512: GCC 12 has a known false positive there
# (see r3pm_silence_gcc_avx512_false_positive in core/CMakeLists.txt).
include(CheckCXXSourceCompiles)
unset(R3PM_TARGET_HAS_AVX512 CACHE)
if(R3PM_MARCH)
  set(CMAKE_REQUIRED_FLAGS "-march=${R3PM_MARCH}")
elseif(R3PM_NATIVE)
  set(CMAKE_REQUIRED_FLAGS "-march=native")
endif()
check_cxx_source_compiles("#ifndef __AVX512F__\n#error no AVX-512\n#endif\nint main() { return 0; }"
                          R3PM_TARGET_HAS_AVX512)
unset(CMAKE_REQUIRED_FLAGS)
# GCC 12.1/12.2 report -Wmaybe-uninitialized on '__Y' inside their own AVX-512
# intrinsics (avx512fintrin.h: `__m512 __Y = __Y;`, the _mm512_undefined_* idiom
# for a merge source that an all-ones mask discards) wherever Eigen's packet or
# GEMM code is inlined for an AVX-512 target; reported upstream with other
# libraries' SIMD code too (google/highway#710, microsoft/onnxruntime#14923). A
# translation unit that inlines that code calls this for itself, so the warning
# stays on everywhere else, and on every other target or compiler.
function(r3pm_silence_gcc_avx512_false_positive)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 12.3 AND
     R3PM_TARGET_HAS_AVX512)
    set_property(SOURCE ${ARGN} DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} APPEND PROPERTY
                 COMPILE_OPTIONS -Wno-maybe-uninitialized)
  endif()
endfunction()
if(R3PM_SANITIZE)
  # A finding stops the program (UBSan only reports by default), so tests fail on it.
  target_compile_options(r3pm_flags INTERFACE -fsanitize=${R3PM_SANITIZE} -fno-sanitize-recover=all
                                              -fno-omit-frame-pointer)
  target_link_options(r3pm_flags INTERFACE -fsanitize=${R3PM_SANITIZE})
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(spdlog CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)

set(R3PM_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
# The tests read the bundled model and CAD library from the sources.
set(R3PM_DEFAULT_MODEL "${CMAKE_CURRENT_SOURCE_DIR}/models/r3pm-default.r3w")
set(R3PM_DEFAULT_CAD_DIR "${CMAKE_CURRENT_SOURCE_DIR}/models/cad")
# The binaries find them in <prefix>/share/r3pm, installed or in the build tree
# (core/include/r3pm/io/bundled_data.h), where these links stand in for a copy.
include(GNUInstallDirs)
set(R3PM_DATA_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/r3pm)
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/r3pm)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/models ${CMAKE_BINARY_DIR}/share/r3pm/models SYMBOLIC)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/models/cad ${CMAKE_BINARY_DIR}/share/r3pm/cad SYMBOLIC)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/models/samples ${CMAKE_BINARY_DIR}/share/r3pm/samples SYMBOLIC)

add_subdirectory(core)
add_subdirectory(core/cli)
if(R3PM_BUILD_SERVER AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server/CMakeLists.txt)
  add_subdirectory(proto)
  add_subdirectory(server)
  add_subdirectory(client)
endif()
if(R3PM_BUILD_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
if(R3PM_BUILD_TRAINER AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/train/CMakeLists.txt)
  add_subdirectory(train)
endif()
if(R3PM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# The fuzz targets: libFuzzer executables (fuzz preset), else corpus replays in ctest.
if(R3PM_FUZZ OR R3PM_BUILD_TESTS)
  add_subdirectory(tests/fuzz)
endif()
# cmake --install: bin/, share/r3pm/, the systemd unit; cpack: the Debian package.
include(deploy/package/packaging.cmake)
