#pragma once
// Which reader a file goes to, chosen by its extension (case-insensitive).

#include <filesystem>
#include <optional>

namespace r3pm::io {

enum class FileFormat { kPly, kPcd, kTextCloud, kStl, kObj, kOff };

std::optional<FileFormat> FormatFromExtension(const std::filesystem::path& path);

// Formats that always describe a surface (a PLY may or may not have faces).
bool IsMeshFormat(FileFormat format);

// ".ply .pcd ..." for error messages.
const char* SupportedExtensions();

}  // namespace r3pm::io
