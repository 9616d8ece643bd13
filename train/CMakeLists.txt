# The trainer is the only part of R3PM that uses libtorch; it is skipped when
# libtorch is not installed (scripts/install-deps.sh installs it).
find_package(Torch CONFIG QUIET GLOBAL)  # GLOBAL: tests/ links the torch targets too
if(NOT Torch_FOUND)
  message(STATUS "libtorch not found: r3pm-train and its tests are not built")
  return()
endif()

add_library(r3pm_train STATIC torch_model.cpp loss.cpp training_data.cpp trainer.cpp evaluation.cpp)
target_include_directories(r3pm_train PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(r3pm_train SYSTEM PUBLIC ${TORCH_INCLUDE_DIRS})
target_link_libraries(r3pm_train PUBLIC r3pm_core ${TORCH_LIBRARIES} PRIVATE r3pm_flags nlohmann_json::nlohmann_json)

add_executable(r3pm-train main.cpp)
target_link_libraries(r3pm-train PRIVATE r3pm_flags r3pm_train CLI11::CLI11)
install(TARGETS r3pm-train RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)
