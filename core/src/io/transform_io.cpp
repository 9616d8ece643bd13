#include "r3pm/io/transform_io.h"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <vector>

#include "r3pm/common/error.h"

namespace r3pm {

Eigen::Matrix4d ReadTransform(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(ErrorCode::kNotFound, path.string() + ": cannot open transform file");
  std::vector<double> values;
  std::string line;
  while (std::getline(in, line)) {
    line = line.substr(0, line.find('#'));
    std::istringstream words(line);
    std::string word;
    while (words >> word) {
      char* end = nullptr;
      const double v = std::strtod(word.c_str(), &end);
      if (end == word.c_str() || *end != '\0')
        throw Error(ErrorCode::kInvalidArgument,
                    path.string() + ": '" + word + "' is not a number");
      values.push_back(v);
    }
  }
  if (values.size() != 16)
    throw Error(ErrorCode::kInvalidArgument, path.string() +
                                                 ": a 4x4 transform needs 16 numbers, found " +
                                                 std::to_string(values.size()));
  Eigen::Matrix4d t;
  for (int i = 0; i < 16; ++i) t(i / 4, i % 4) = values[static_cast<size_t>(i)];
  if (!t.allFinite())
    throw Error(ErrorCode::kInvalidArgument, path.string() + ": transform has non-finite entries");
  if (t.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
    throw Error(ErrorCode::kInvalidArgument,
                path.string() + ": the last row of a rigid transform must be 0 0 0 1");
  return t;
}

void WriteTransform(const std::filesystem::path& path, const Eigen::Matrix4d& transform,
                    const std::string& comment) {
  std::ofstream out(path);
  if (!out) throw Error(ErrorCode::kNotFound, path.string() + ": cannot write transform file");
  if (!comment.empty()) out << "# " << comment << "\n";
  out << std::setprecision(17);
  for (int r = 0; r < 4; ++r)
    out << transform(r, 0) << " " << transform(r, 1) << " " << transform(r, 2) << " "
        << transform(r, 3) << "\n";
  if (!out) throw Error(ErrorCode::kDataLoss, path.string() + ": write failed");
}

}  // namespace r3pm
