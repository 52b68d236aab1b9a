// 16-bit depth PNGs and the segment picture, through libpng's classic API (the simplified API applies
// gamma to 16-bit data). libpng reports errors by longjmp: the setjmp frames below hold no C++ objects.
#include <png.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "core/image_io.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/recon/io.hpp"

namespace facet::recon {
namespace {

// Largest depth image facet reads: 16384 pixels a side, 64 M pixels (128 MB) in all.
constexpr std::uint32_t kMaxSide = 16384;
constexpr std::uint64_t kMaxPixels = 1ull << 26;

struct PngError {
  char message[256] = {0};
};

void onPngError(png_structp png, png_const_charp msg) {
  auto* e = static_cast<PngError*>(png_get_error_ptr(png));
  std::snprintf(e->message, sizeof e->message, "%s", msg);
  png_longjmp(png, 1);
}
void onPngWarning(png_structp, png_const_charp) {}

// Returns 0 on success; on failure err holds libpng's message. *pixels is malloc'ed (freed on failure).
int readGray16(std::FILE* f, PngError* err, png_uint_32* w, png_uint_32* h, int* bit_depth, int* color,
               std::uint16_t** pixels) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, err, onPngError, onPngWarning);
  if (png == nullptr) return 1;
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return 1;
  }
  *pixels = nullptr;
  if (setjmp(png_jmpbuf(png))) {
    std::free(*pixels);
    *pixels = nullptr;
    png_destroy_read_struct(&png, &info, nullptr);
    return 1;
  }
  png_init_io(png, f);
  png_read_info(png, info);
  *w = png_get_image_width(png, info);
  *h = png_get_image_height(png, info);
  *bit_depth = png_get_bit_depth(png, info);
  *color = png_get_color_type(png, info);
  if (*bit_depth != 16 || *color != PNG_COLOR_TYPE_GRAY || *w == 0 || *h == 0 || *w > kMaxSide || *h > kMaxSide ||
      std::uint64_t{*w} * *h > kMaxPixels) {
    png_destroy_read_struct(&png, &info, nullptr);
    return 2;
  }
  png_set_swap(png);  // host order (little endian) instead of PNG's big endian
  const int passes = png_set_interlace_handling(png);  // Adam7 images: every pass fills in the same rows
  png_read_update_info(png, info);
  *pixels = static_cast<std::uint16_t*>(std::malloc(static_cast<std::size_t>(*w) * *h * 2));
  if (*pixels == nullptr) png_error(png, "out of memory");
  std::memset(*pixels, 0, static_cast<std::size_t>(*w) * *h * 2);
  for (int pass = 0; pass < passes; ++pass) {
    for (png_uint_32 y = 0; y < *h; ++y) {
      png_read_row(png, reinterpret_cast<png_bytep>(*pixels + static_cast<std::size_t>(y) * *w), nullptr);
    }
  }
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return 0;
}

}  // namespace

DepthImage16 loadDepthPng(const std::filesystem::path& path) {
  std::FILE* f = std::fopen(path.string().c_str(), "rb");
  if (f == nullptr) throw Error(fmt::format("{}: cannot open the depth image", path.string()), ErrorCode::kInvalidFile);
  // The signature and the IHDR chunk (always first) are checked here, before libpng sees the file, so
  // that a foreign file or an absurd size gets a clear answer and no allocation.
  unsigned char head[29] = {0};
  const std::size_t got = std::fread(head, 1, sizeof head, f);
  if (got < 8 || png_sig_cmp(head, 0, 8) != 0) {
    std::fclose(f);
    throw Error(fmt::format("{}: not a PNG file", path.string()), ErrorCode::kInvalidFile);
  }
  auto be32 = [&](int at) {
    return std::uint32_t{head[at]} << 24 | std::uint32_t{head[at + 1]} << 16 | std::uint32_t{head[at + 2]} << 8 |
           std::uint32_t{head[at + 3]};
  };
  if (got < sizeof head || be32(8) != 13 || std::memcmp(head + 12, "IHDR", 4) != 0) {
    std::fclose(f);
    throw Error(fmt::format("{}: broken PNG: no IHDR chunk after the signature", path.string()),
                ErrorCode::kInvalidFile);
  }
  const std::uint32_t head_w = be32(16), head_h = be32(20);
  if (head[24] != 16 || head[25] != PNG_COLOR_TYPE_GRAY) {
    std::fclose(f);
    throw Error(fmt::format("{}: depth PNG must be 16-bit greyscale (got {}-bit, colour type {})", path.string(),
                            int{head[24]}, int{head[25]}),
                ErrorCode::kInvalidFile);
  }
  if (head_w == 0 || head_h == 0 || head_w > kMaxSide || head_h > kMaxSide ||
      std::uint64_t{head_w} * head_h > kMaxPixels) {
    std::fclose(f);
    throw Error(fmt::format("{}: depth PNG of {} x {} pixels is empty or larger than facet reads ({} x {}, {} pixels)",
                            path.string(), head_w, head_h, kMaxSide, kMaxSide, kMaxPixels),
                ErrorCode::kInvalidFile);
  }
  std::rewind(f);
  PngError err;
  png_uint_32 w = 0, h = 0;
  int depth = 0, color = 0;
  std::uint16_t* pixels = nullptr;
  const int rc = readGray16(f, &err, &w, &h, &depth, &color, &pixels);
  std::fclose(f);
  if (rc == 2) {
    throw Error(fmt::format("{}: depth PNG must be 16-bit greyscale (got {}-bit, colour type {})", path.string(), depth,
                            color),
                ErrorCode::kInvalidFile);
  }
  if (rc != 0) throw Error(fmt::format("{}: broken PNG: {}", path.string(), err.message), ErrorCode::kInvalidFile);
  DepthImage16 img;
  img.width = static_cast<int>(w);
  img.height = static_cast<int>(h);
  img.data.assign(pixels, pixels + static_cast<std::size_t>(w) * h);
  std::free(pixels);
  return img;
}

void saveDepthPng(const DepthImage16& image, const std::filesystem::path& path) {
  if (image.width <= 0 || image.height <= 0 ||
      image.data.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height)) {
    throw Error(fmt::format("saveDepthPng: image size {} x {} does not match {} values", image.width, image.height,
                            image.data.size()));
  }
  io::writePngGray16(path, image.width, image.height, image.data);
}

void saveSegmentsPng(const OrganizedCloud& cloud, const ReconstructResult& result, const std::filesystem::path& path) {
  const std::size_t n = static_cast<std::size_t>(cloud.width) * static_cast<std::size_t>(cloud.height);
  if (cloud.points.size() != n || result.labels.size() != n) {
    throw Error("saveSegmentsPng: cloud and reconstruction labels differ in size");
  }
  float zmin = 1e9f, zmax = 0.0f;
  for (const auto& p : cloud.points) {
    if (OrganizedCloud::valid(p)) {
      zmin = std::min(zmin, p.z());
      zmax = std::max(zmax, p.z());
    }
  }
  const float range = std::max(1e-3f, zmax - zmin);
  std::vector<unsigned char> rgb(n * 3, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = cloud.points[i];
    const float grey = OrganizedCloud::valid(p) ? 60.0f + 160.0f * (zmax - p.z()) / range : 0.0f;
    for (int c = 0; c < 3; ++c) rgb[3 * i + static_cast<std::size_t>(c)] = static_cast<unsigned char>(grey);
    if (result.labels[i] == brep::kNoFace) continue;
    const auto col = brep::faceColor(result.labels[i]);
    for (int c = 0; c < 3; ++c) {
      rgb[3 * i + static_cast<std::size_t>(c)] =
          static_cast<unsigned char>(0.35f * grey + 0.65f * static_cast<float>(col[static_cast<std::size_t>(c)]));
    }
  }
  io::writePngRgb(path, cloud.width, cloud.height, rgb);
}

}  // namespace facet::recon
