find_package(gRPC CONFIG REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)
# OpenSSL (a dependency of gRPC's own TLS) checks the PEM files at start-up and
# hashes bearer tokens.
find_package(OpenSSL REQUIRED)

# Everything but main(), so that the tests run the same server in-process.
file(GLOB _server_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM _server_srcs ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(r3pm_server STATIC ${_server_srcs})
target_include_directories(r3pm_server PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(r3pm_server
  PUBLIC r3pm_pipeline r3pm_proto gRPC::grpc++ CLI11::CLI11 spdlog::spdlog
  PRIVATE r3pm_flags gRPC::grpc++_reflection prometheus-cpp::core prometheus-cpp::pull
          nlohmann_json::nlohmann_json OpenSSL::Crypto)
target_compile_definitions(r3pm_server PRIVATE
  R3PM_VERSION="${PROJECT_VERSION}"
  R3PM_BUILD_TYPE="${CMAKE_BUILD_TYPE}")

add_executable(r3pm-server main.cpp)
target_link_libraries(r3pm-server PRIVATE r3pm_flags r3pm_server)
install(TARGETS r3pm-server RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
