#pragma once
// 4x4 transforms as text: four rows of four numbers, '#' comments allowed.
// Used for initial guesses, ground-truth poses and benchmark manifests.

#include <Eigen/Core>
#include <filesystem>
#include <string>

namespace r3pm {

// Throws r3pm::Error naming the file: missing, not 16 numbers, non-finite, or
// a last row other than 0 0 0 1.
Eigen::Matrix4d ReadTransform(const std::filesystem::path& path);
void WriteTransform(const std::filesystem::path& path, const Eigen::Matrix4d& transform,
                    const std::string& comment = "");

}  // namespace r3pm
