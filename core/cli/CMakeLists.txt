# Flags shared by every tool that registers (r3pm register, r3pm-bench).
add_library(r3pm_cli_flags STATIC flags/hypothesis_flags.cpp)
target_include_directories(r3pm_cli_flags PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/flags)
target_link_libraries(r3pm_cli_flags PRIVATE r3pm_flags PUBLIC r3pm_core CLI11::CLI11)

# The inspection report's picture (r3pm inspect --report), drawn headless with
# cairo; a library of its own so that its test links it without the whole tool.
# GLOBAL: its test reads the PNG back with cairo too.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET GLOBAL cairo)
add_library(r3pm_report STATIC report/inspection_picture.cpp)
target_include_directories(r3pm_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})  # "report/..."
target_link_libraries(r3pm_report PRIVATE r3pm_flags PkgConfig::CAIRO PUBLIC r3pm_inspection)
# Eigen's AVX-512 packet code inlined here: GCC 12's '__Y' false positive
# (root CMakeLists.txt).
r3pm_silence_gcc_avx512_false_positive(report/inspection_picture.cpp)

file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(_srcs)
  add_executable(r3pm ${_srcs})
  target_link_libraries(r3pm PRIVATE r3pm_flags r3pm_core r3pm_cli_flags r3pm_report CLI11::CLI11
                                     nlohmann_json::nlohmann_json)
  target_compile_definitions(r3pm PRIVATE
    R3PM_VERSION="${PROJECT_VERSION}")
  install(TARGETS r3pm RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
endif()
