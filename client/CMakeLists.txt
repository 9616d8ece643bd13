# r3pm-client: the C++ command-line client. It needs only the API (r3pm_proto) and
# the core's cloud readers (r3pm_io, no PCL) to read scan files.
find_package(gRPC CONFIG REQUIRED)
add_library(r3pm_client STATIC scan_upload.cpp result_format.cpp channel.cpp request_flags.cpp
                               load_generator.cpp)
target_include_directories(r3pm_client PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(r3pm_client PUBLIC r3pm_proto r3pm_io Threads::Threads
                      PRIVATE r3pm_flags nlohmann_json::nlohmann_json CLI11::CLI11)

add_executable(r3pm-client main.cpp)
target_link_libraries(r3pm-client PRIVATE r3pm_flags r3pm_client CLI11::CLI11)
target_compile_definitions(r3pm-client PRIVATE R3PM_VERSION="${PROJECT_VERSION}")
install(TARGETS r3pm-client RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

add_subdirectory(python)
