#pragma once
// Reading the small files the server's security settings name (certificates,
// keys, the bearer token), with errors that say which setting and which file.

#include <filesystem>
#include <string>

namespace r3pm::server {

// The whole file. `what` names the setting ("TLS private key (--tls-key)") for the
// messages. Throws r3pm::Error when the file is missing, not a regular file,
// unreadable or empty. When `secret`, logs a warning if other users may read it.
std::string ReadSecurityFile(const std::filesystem::path& path, const std::string& what,
                             bool secret);

}  // namespace r3pm::server
