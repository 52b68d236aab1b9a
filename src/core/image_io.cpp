#include "core/image_io.hpp"

#include <fmt/format.h>
#include <png.h>

#include <cstdio>
#include <cstring>

#include "facet/core/error.hpp"
#include "facet/core/fault.hpp"

namespace facet::io {
namespace {

void writePng(const std::filesystem::path& path, int width, int height, int color_type, int bit_depth,
              const std::uint8_t* rows, std::size_t row_bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) throw Error(fmt::format("{}: cannot write PNG", path.string()), ErrorCode::kInvalidFile);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png != nullptr ? png_create_info_struct(png) : nullptr;
  if (png == nullptr || info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
    throw Error(fmt::format("{}: libpng failed to write the image", path.string()), ErrorCode::kInvalidFile);
  }
  png_init_io(png, f);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), bit_depth, color_type,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  if (bit_depth == 16) png_set_swap(png);  // our samples are little-endian in memory
  for (int j = 0; j < height; ++j) {
    png_write_row(png, const_cast<png_bytep>(rows + static_cast<std::size_t>(j) * row_bytes));
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  const bool ok = std::fflush(f) == 0 && !std::ferror(f) && !fault::tripWrite(fault::Site::kFileWrite, path.c_str());
  std::fclose(f);
  if (!ok) {
    std::filesystem::remove(path);
    throw Error(fmt::format("{}: write failed (disk full?)", path.string()), ErrorCode::kInvalidFile);
  }
}

}  // namespace

void writePngRgb(const std::filesystem::path& path, int width, int height, const std::vector<std::uint8_t>& rgb) {
  if (rgb.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3) {
    throw Error(fmt::format("{}: RGB buffer size does not match {} x {}", path.string(), width, height));
  }
  writePng(path, width, height, PNG_COLOR_TYPE_RGB, 8, rgb.data(), static_cast<std::size_t>(width) * 3);
}

void writePngGray16(const std::filesystem::path& path, int width, int height, const std::vector<std::uint16_t>& grey) {
  if (grey.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height)) {
    throw Error(fmt::format("{}: grey buffer size does not match {} x {}", path.string(), width, height));
  }
  writePng(path, width, height, PNG_COLOR_TYPE_GRAY, 16, reinterpret_cast<const std::uint8_t*>(grey.data()),
           static_cast<std::size_t>(width) * 2);
}

PngHeader readPngHeader(const std::filesystem::path& path, const char* what) {
  std::FILE* f = std::fopen(path.string().c_str(), "rb");
  if (f == nullptr) throw Error(fmt::format("{}: cannot open the {}", path.string(), what), ErrorCode::kInvalidFile);
  unsigned char head[29] = {0};
  const std::size_t got = std::fread(head, 1, sizeof head, f);
  std::fclose(f);
  if (got == 0) throw Error(fmt::format("{}: the {} file is empty", path.string(), what), ErrorCode::kInvalidFile);
  if (got < 8 || png_sig_cmp(head, 0, 8) != 0)
    throw Error(fmt::format("{}: not a PNG file", path.string()), ErrorCode::kInvalidFile);
  auto be32 = [&](int at) {
    return std::uint32_t{head[at]} << 24 | std::uint32_t{head[at + 1]} << 16 | std::uint32_t{head[at + 2]} << 8 |
           std::uint32_t{head[at + 3]};
  };
  if (got < sizeof head || be32(8) != 13 || std::memcmp(head + 12, "IHDR", 4) != 0)
    throw Error(fmt::format("{}: broken PNG: no IHDR chunk after the signature", path.string()),
                ErrorCode::kInvalidFile);
  const PngHeader h{be32(16), be32(20), head[24], head[25]};
  if (h.width == 0 || h.height == 0 || h.width > kMaxPngSide || h.height > kMaxPngSide ||
      std::uint64_t{h.width} * h.height > kMaxPngPixels)
    throw Error(fmt::format("{}: {} of {} x {} pixels is empty or larger than facet reads ({} x {}, {} pixels)",
                            path.string(), what, h.width, h.height, kMaxPngSide, kMaxPngSide, kMaxPngPixels),
                ErrorCode::kInvalidFile);
  return h;
}

std::vector<std::uint8_t> readPngRgb(const std::filesystem::path& path, int& width, int& height, int max_bit_depth) {
  const PngHeader h = readPngHeader(path, "image");
  if (h.bit_depth > max_bit_depth)
    throw Error(fmt::format("{}: a {}-bit PNG; {}-bit images are read here (grey or colour)", path.string(),
                            h.bit_depth, max_bit_depth),
                ErrorCode::kInvalidFile);
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (png_image_begin_read_from_file(&image, path.c_str()) == 0) {
    const std::string why = image.message;
    png_image_free(&image);
    throw Error(fmt::format("{}: cannot read the PNG ({})", path.string(), why), ErrorCode::kInvalidFile);
  }
  image.format = PNG_FORMAT_RGB;
  std::vector<std::uint8_t> rgb(PNG_IMAGE_SIZE(image));
  if (png_image_finish_read(&image, nullptr, rgb.data(), 0, nullptr) == 0) {
    const std::string why = image.message;
    png_image_free(&image);
    throw Error(fmt::format("{}: cannot read the PNG ({})", path.string(), why), ErrorCode::kInvalidFile);
  }
  width = static_cast<int>(image.width);
  height = static_cast<int>(image.height);
  return rgb;
}

}  // namespace facet::io
