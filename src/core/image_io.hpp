#pragma once
// Internal: PNG writing and reading colour (libpng), shared by every picture facet writes.
#include <cstdint>
#include <filesystem>
#include <vector>

namespace facet::io {

/// 8-bit RGB image, row-major, 3 bytes per pixel.
void writePngRgb(const std::filesystem::path& path, int width, int height, const std::vector<std::uint8_t>& rgb);
/// Reads an 8-bit PNG of any colour type as RGB (width, height, 3 bytes per pixel); throws
/// facet::Error (kInvalidFile) naming the file when it cannot be read.
std::vector<std::uint8_t> readPngRgb(const std::filesystem::path& path, int& width, int& height);
/// 16-bit grey image (e.g. depth in a stated unit), row-major.
void writePngGray16(const std::filesystem::path& path, int width, int height, const std::vector<std::uint16_t>& grey);

}  // namespace facet::io
