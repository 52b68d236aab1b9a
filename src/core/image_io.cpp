#include "core/image_io.hpp"

#include <fmt/format.h>
#include <png.h>

#include <cstdio>

#include "facet/core/error.hpp"

namespace facet::io {
namespace {

void writePng(const std::filesystem::path& path, int width, int height, int color_type, int bit_depth,
              const std::uint8_t* rows, std::size_t row_bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) throw Error(fmt::format("{}: cannot write PNG", path.string()));
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png != nullptr ? png_create_info_struct(png) : nullptr;
  if (png == nullptr || info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
    throw Error(fmt::format("{}: libpng failed to write the image", path.string()));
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
  std::fclose(f);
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

std::vector<std::uint8_t> readPngRgb(const std::filesystem::path& path, int& width, int& height) {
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
