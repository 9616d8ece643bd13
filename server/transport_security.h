#pragma once
// The gRPC port's credentials: plaintext, TLS, or mutual TLS, from PEM files.
// The files are read and checked here, with OpenSSL, so that a wrong file stops
// the server with a message naming it; gRPC itself would only fail the bind.

#include <grpcpp/security/server_credentials.h>

#include <memory>
#include <string>

#include "server/config.h"

namespace r3pm::server {

// Insecure credentials when the config names no certificate. Throws r3pm::Error
// naming the file that is missing, unreadable, holds no (or corrupt) PEM, holds an
// expired certificate, or a key that does not belong to the certificate.
std::shared_ptr<grpc::ServerCredentials> MakeServerCredentials(const ServerConfig& config);

// "plaintext", "TLS" or "mutual TLS", for the start-up log line.
std::string TransportDescription(const ServerConfig& config);

}  // namespace r3pm::server
