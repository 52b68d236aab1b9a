// Depth-PNG input: any bytes → a 16-bit image of the size its header gives, or facet::Error.
#include <cstdint>

#include "facet/core/error.hpp"
#include "facet/recon/io.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto& path = facet::fuzz::writeScratch(data, size, ".png");
  try {
    const facet::recon::DepthImage16 image = facet::recon::loadDepthPng(path);
    FACET_FUZZ_EXPECT(image.width > 0 && image.height > 0, "depth PNG with an empty size accepted");
    FACET_FUZZ_EXPECT(image.data.size() == static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height),
                      "depth PNG pixel count differs from width x height");
  } catch (const facet::Error&) {
  }
  return 0;
}
