#pragma once
/// @file
/// Fault injection, for tests and soak runs: make the n-th call at a site fail as the real fault
/// would, to check that every failure ends in a clear facet::Error and leaves the world model as it was.
/// Off unless armed; an unarmed site costs one relaxed atomic load.
///
///     facet::fault::failNth(facet::fault::Site::kVulkanSubmission, 1);  // the next vkQueueSubmit fails
///     EXPECT_THROW(tracker.integrate(view, pose), facet::Error);
///
/// Sites count calls from the moment they are armed; each arming fires once. Thread-safe.

#include <cstdint>

namespace facet::fault {

enum class Site {
  kVulkanAllocation,  ///< vkAllocateMemory returns VK_ERROR_OUT_OF_DEVICE_MEMORY
  kVulkanSubmission,  ///< vkQueueSubmit returns VK_ERROR_OUT_OF_DEVICE_MEMORY
  kReconstruction,    ///< recon::reconstruct throws facet::Error
  kVulkanDeviceLost,  ///< vkQueueSubmit returns VK_ERROR_DEVICE_LOST (the projector then counts as lost)
};

/// Arms `site`: its n-th call from now (1 = the next one) fails. n = 0 disarms it.
void failNth(Site site, std::uint64_t n);
/// Disarms every site.
void clear();
/// Faults injected at `site` since the process started.
std::uint64_t injected(Site site);
/// Name of the site, as errors print it ("vulkan-allocation", ...).
const char* toString(Site site);

/// For the library's sites: counts one call at `site` and returns true when this call must fail.
bool trip(Site site);

}  // namespace facet::fault
