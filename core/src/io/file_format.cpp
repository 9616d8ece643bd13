#include "file_format.h"

#include <cctype>
#include <string>
#include <string_view>
#include <utility>

namespace r3pm::io {

std::optional<FileFormat> FormatFromExtension(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  static constexpr std::pair<std::string_view, FileFormat> kExtensions[] = {
      {".ply", FileFormat::kPly},       {".pcd", FileFormat::kPcd},
      {".xyz", FileFormat::kTextCloud}, {".txt", FileFormat::kTextCloud},
      {".pts", FileFormat::kTextCloud}, {".csv", FileFormat::kTextCloud},
      {".stl", FileFormat::kStl},       {".obj", FileFormat::kObj},
      {".off", FileFormat::kOff},
  };
  for (const auto& [known, format] : kExtensions)
    if (known == extension) return format;
  return std::nullopt;
}

bool IsMeshFormat(FileFormat format) {
  return format == FileFormat::kStl || format == FileFormat::kObj || format == FileFormat::kOff;
}

const char* SupportedExtensions() {
  return ".ply .pcd .xyz .txt .pts .csv .stl .obj .off";
}

}  // namespace r3pm::io
