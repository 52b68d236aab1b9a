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

// Largest depth image facet reads: io::kMaxPngSide a side, io::kMaxPngPixels (128 MB) in all.
constexpr std::uint32_t kMaxSide = io::kMaxPngSide;
constexpr std::uint64_t kMaxPixels = io::kMaxPngPixels;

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
  png_set_swap(png);                                   // host order (little endian) instead of PNG's big endian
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
  const io::PngHeader head = io::readPngHeader(path, "depth PNG");
  if (head.bit_depth != 16 || head.colour_type != PNG_COLOR_TYPE_GRAY)
    throw Error(fmt::format("{}: depth PNG must be 16-bit greyscale (got {}-bit, colour type {})", path.string(),
                            head.bit_depth, head.colour_type),
                ErrorCode::kInvalidFile);
  std::FILE* f = std::fopen(path.string().c_str(), "rb");
  if (f == nullptr) throw Error(fmt::format("{}: cannot open the depth image", path.string()), ErrorCode::kInvalidFile);
  PngError err;
  png_uint_32 w = 0, h = 0;
  int depth = 0, color = 0;
  std::uint16_t* pixels = nullptr;
  const int rc = readGray16(f, &err, &w, &h, &depth, &color, &pixels);
  std::fclose(f);
  if (rc == 2) {
    throw Error(
        fmt::format("{}: depth PNG must be 16-bit greyscale (got {}-bit, colour type {})", path.string(), depth, color),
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
