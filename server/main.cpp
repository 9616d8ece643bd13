// r3pm-server: parses flags, then runs the server until SIGTERM/SIGINT.

#include <exception>
#include <iostream>

#include "server/config.h"
#include "server/request_log.h"
#include "server/server.h"

int main(int argc, char** argv) {
  int exit_code = 0;
  std::optional<r3pm::server::ServerConfig> config;
  try {
    config = r3pm::server::ParseServerConfig(argc, argv, &exit_code);
  } catch (const std::exception& e) {
    std::cerr << "r3pm-server: " << e.what() << "\n";
    return 2;
  }
  if (!config) return exit_code;
  r3pm::server::ConfigureLogging(config->log_format, config->log_level);
  return r3pm::server::RunServer(*config);
}
