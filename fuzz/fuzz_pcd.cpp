// PCD input: any bytes → an organized cloud of the size its header gives, or facet::Error; the
// header and sizes are checked before PCL parses anything.
#include <cstdint>

#include "facet/core/error.hpp"
#include "facet/recon/io.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto& path = facet::fuzz::writeScratch(data, size, ".pcd");
  try {
    const facet::recon::OrganizedCloud cloud = facet::recon::loadPcd(path);
    FACET_FUZZ_EXPECT(cloud.width > 0 && cloud.height > 0, "PCD with an empty size accepted");
    FACET_FUZZ_EXPECT(cloud.points.size() == static_cast<std::size_t>(cloud.width) * static_cast<std::size_t>(cloud.height),
                      "PCD point count differs from width x height");
  } catch (const facet::Error&) {
  }
  return 0;
}
