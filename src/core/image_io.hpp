#pragma once
// Internal: PNG writing (libpng) and the pose text file (four lines of four numbers).
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <vector>

namespace facet::io {

/// 8-bit RGB image, row-major, 3 bytes per pixel.
void writePngRgb(const std::filesystem::path& path, int width, int height, const std::vector<std::uint8_t>& rgb);
/// 16-bit grey image (e.g. depth in a stated unit), row-major.
void writePngGray16(const std::filesystem::path& path, int width, int height, const std::vector<std::uint16_t>& grey);

/// Reads `T.txt`: a 4 × 4 rigid transform as four lines of four numbers (row-major, metres).
Eigen::Isometry3d readPoseFile(const std::filesystem::path& path);

}  // namespace facet::io
