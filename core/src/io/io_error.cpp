#include "io_error.h"

namespace r3pm::io {

void ThrowFileError(ErrorCode code, const std::filesystem::path& path, const std::string& what) {
  throw Error(code, path.string() + ": " + what);
}

}  // namespace r3pm::io
