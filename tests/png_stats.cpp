// png_stats FILE.png: how varied a picture is, for tests that must tell a rendered page from a blank one
// (tests/report_browser.py). Prints {"width", "height", "colours", "background_share"} as JSON, where
// the background is the most frequent colour; exits 1 naming the file when it cannot be read.
#include <png.h>

#include <cstdint>
#include <cstdio>
#include <unordered_map>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: png_stats FILE.png\n");
    return 1;
  }
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  if (png_image_begin_read_from_file(&png, argv[1]) == 0) {
    std::fprintf(stderr, "png_stats: %s: %s\n", argv[1], png.message);
    return 1;
  }
  png.format = PNG_FORMAT_RGB;
  std::vector<std::uint8_t> rgb(PNG_IMAGE_SIZE(png));
  if (png_image_finish_read(&png, nullptr, rgb.data(), 0, nullptr) == 0) {
    std::fprintf(stderr, "png_stats: %s: %s\n", argv[1], png.message);
    return 1;
  }
  std::unordered_map<std::uint32_t, std::size_t> count;
  for (std::size_t k = 0; k + 2 < rgb.size(); k += 3)
    ++count[(std::uint32_t{rgb[k]} << 16) | (std::uint32_t{rgb[k + 1]} << 8) | rgb[k + 2]];
  std::size_t most = 0;
  for (const auto& [colour, n] : count) most = n > most ? n : most;
  const std::size_t pixels = rgb.size() / 3;
  std::printf("{\"width\": %u, \"height\": %u, \"colours\": %zu, \"background_share\": %.4f}\n", png.width, png.height,
              count.size(), pixels ? static_cast<double>(most) / static_cast<double>(pixels) : 1.0);
  return 0;
}
