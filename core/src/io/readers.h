#pragma once
// One reader per file format. Each parses the file's bytes (already in
// memory) and names `path` in every error it throws.

#include <filesystem>
#include <string_view>

#include "mesh_data.h"

namespace r3pm::io {

MeshData ReadPlyBytes(const std::filesystem::path& path, std::string_view bytes);
MeshData ReadPcdBytes(const std::filesystem::path& path, std::string_view bytes);
MeshData ReadTextCloudBytes(const std::filesystem::path& path, std::string_view bytes);
MeshData ReadStlBytes(const std::filesystem::path& path, std::string_view bytes);
MeshData ReadObjBytes(const std::filesystem::path& path, std::string_view bytes);
MeshData ReadOffBytes(const std::filesystem::path& path, std::string_view bytes);

}  // namespace r3pm::io
