#pragma once
// Internal: PNG writing and reading colour (libpng), shared by every picture facet writes.
#include <cstdint>
#include <filesystem>
#include <vector>

namespace facet::io {

/// What a PNG's signature and IHDR chunk say.
struct PngHeader {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  int bit_depth = 0;
  int colour_type = 0;  ///< PNG_COLOR_TYPE_*
};

/// Largest PNG facet reads: 16384 pixels a side, 64 M pixels.
inline constexpr std::uint32_t kMaxPngSide = 16384;
inline constexpr std::uint64_t kMaxPngPixels = 1ull << 26;

/// Reads and checks the signature and the IHDR chunk (always first) before libpng sees the file, so a
/// foreign file or an absurd size gets a clear answer and no allocation. Throws facet::Error
/// (kInvalidFile) naming the file: cannot open, empty, not a PNG, no IHDR, a size of 0 or beyond the
/// limits above. `what` names the image in the messages ("depth PNG", "image").
PngHeader readPngHeader(const std::filesystem::path& path, const char* what);

/// 8-bit RGB image, row-major, 3 bytes per pixel.
void writePngRgb(const std::filesystem::path& path, int width, int height, const std::vector<std::uint8_t>& rgb);
/// Reads a PNG of any colour type as 8-bit RGB (width, height, 3 bytes per pixel), its header checked
/// first (readPngHeader); a file of more than `max_bit_depth` bits per sample is refused there, before
/// libpng reads it (16-bit files are otherwise converted, not linearly). Throws facet::Error
/// (kInvalidFile) naming the file when it cannot be read.
std::vector<std::uint8_t> readPngRgb(const std::filesystem::path& path, int& width, int& height,
                                     int max_bit_depth = 16);
/// 16-bit grey image (e.g. depth in a stated unit), row-major.
void writePngGray16(const std::filesystem::path& path, int width, int height, const std::vector<std::uint16_t>& grey);

}  // namespace facet::io
