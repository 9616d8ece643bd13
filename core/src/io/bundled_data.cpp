#include "r3pm/io/bundled_data.h"

#include <system_error>

namespace r3pm {
namespace {

std::filesystem::path ExecutableDir() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec || exe.empty()) return std::filesystem::current_path(ec);
  return exe.parent_path();
}

std::filesystem::path FindBundledDataDir() {
  const std::filesystem::path start = ExecutableDir();
  std::filesystem::path dir = start;
  for (int level = 0; level <= 3 && !dir.empty(); ++level) {
    dir = dir.parent_path();
    std::error_code ec;
    const std::filesystem::path candidate = dir / "share" / "r3pm";
    if (std::filesystem::is_directory(candidate, ec)) return candidate;
    if (dir == dir.root_path()) break;
  }
  return (start / ".." / "share" / "r3pm").lexically_normal();
}

}  // namespace

std::filesystem::path BundledDataDir() {
  static const std::filesystem::path dir = FindBundledDataDir();
  return dir;
}

std::filesystem::path DefaultModelPath() {
  return BundledDataDir() / "models" / "r3pm-default.r3w";
}

std::filesystem::path DefaultCadDir() {
  return BundledDataDir() / "cad";
}

std::filesystem::path BundledSample(const std::filesystem::path& name) {
  return BundledDataDir() / "samples" / name;
}

}  // namespace r3pm
