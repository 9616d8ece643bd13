#include "server/security_file.h"

#include <spdlog/spdlog.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include "r3pm/common/error.h"

namespace r3pm::server {

std::string ReadSecurityFile(const std::filesystem::path& path, const std::string& what,
                             bool secret) {
  const std::string named = "the " + what + " '" + path.string() + "'";
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) {
    throw Error(ErrorCode::kNotFound, "cannot read " + named + ": no such file");
  }
  if (!std::filesystem::is_regular_file(status)) {
    throw Error(ErrorCode::kInvalidArgument, "cannot read " + named + ": not a regular file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw Error(ErrorCode::kNotFound, "cannot read " + named + ": " + std::strerror(errno));
  }
  std::string text{std::istreambuf_iterator<char>(in), {}};
  if (in.bad()) throw Error(ErrorCode::kDataLoss, "cannot read " + named + ": read error");
  if (text.empty()) throw Error(ErrorCode::kInvalidArgument, named + " is empty");
  using std::filesystem::perms;
  if (secret && (status.permissions() & (perms::group_read | perms::others_read)) != perms::none) {
    // A warning, not an error: a Kubernetes secret volume is 0644 unless its
    // defaultMode says otherwise, and a container may have no other users.
    spdlog::warn("{} is readable by other users; restrict it (chmod 600, or defaultMode 0400)",
                 named);
  }
  return text;
}

}  // namespace r3pm::server
