// PCD input: any bytes → an organized cloud of the size its header gives, or facet::Error; the header
// and sizes are checked before the body is read.
#include <cstdint>

#include "facet/recon/io.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  facet::fuzz::expectGridFromFile(
      data, size, ".pcd", [](const auto& path) { return facet::recon::loadPcd(path); },
      [](const facet::recon::OrganizedCloud& cloud) { return cloud.points.size(); });
  return 0;
}
