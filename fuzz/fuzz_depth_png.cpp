// Depth-PNG input: any bytes → a 16-bit image of the size its header gives, or facet::Error.
#include <cstdint>

#include "facet/recon/io.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  facet::fuzz::expectGridFromFile(
      data, size, ".png", [](const auto& path) { return facet::recon::loadDepthPng(path); },
      [](const facet::recon::DepthImage16& image) { return image.data.size(); });
  return 0;
}
