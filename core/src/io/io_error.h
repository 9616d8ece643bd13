#pragma once
// Every reader and writer error names the file first, so a caller can show the
// message unchanged ("<path>: <what is wrong>").

#include <filesystem>
#include <string>

#include "r3pm/common/error.h"

namespace r3pm::io {

[[noreturn]] void ThrowFileError(ErrorCode code, const std::filesystem::path& path,
                                 const std::string& what);

}  // namespace r3pm::io
