file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(_srcs)
  add_executable(r3pm ${_srcs})
  target_link_libraries(r3pm PRIVATE r3pm_flags r3pm_core CLI11::CLI11 nlohmann_json::nlohmann_json)
  target_compile_definitions(r3pm PRIVATE
    R3PM_VERSION="${PROJECT_VERSION}"
    R3PM_DEFAULT_MODEL="${R3PM_DEFAULT_MODEL}"
    R3PM_DEFAULT_CAD_DIR="${R3PM_DEFAULT_CAD_DIR}")
  install(TARGETS r3pm RUNTIME DESTINATION bin)
endif()
