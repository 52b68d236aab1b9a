#pragma once
/// @file
/// Fault injection, for tests and soak runs: make the n-th call at a site fail as the real fault
/// would, to check that every failure ends in a clear facet::Error and leaves the world model as it was.
/// Off unless armed; an unarmed site costs a call_once check (FACET_FAULT, read once) and one relaxed
/// atomic load.
///
///     facet::fault::failNth(facet::fault::Site::kVulkanSubmission, 1);  // the next vkQueueSubmit fails
///     EXPECT_THROW(tracker.integrate(view, pose), facet::Error);
///
/// Sites count calls from the moment they are armed; each arming fires once. Thread-safe.
///
/// A process can be armed from outside (the CLI tests): FACET_FAULT="site:n[,site:n...]" arms each
/// named site at the first call of any site, and FACET_FAULT_PATH=text makes the two file sites count
/// only writes to a path containing that text. A malformed FACET_FAULT throws facet::Error there.

#include <cstdint>

namespace facet::fault {

enum class Site {
  kVulkanAllocation,  ///< vkAllocateMemory returns VK_ERROR_OUT_OF_DEVICE_MEMORY
  kVulkanSubmission,  ///< vkQueueSubmit returns VK_ERROR_OUT_OF_DEVICE_MEMORY
  kReconstruction,    ///< recon::reconstruct throws facet::Error
  kVulkanDeviceLost,  ///< vkQueueSubmit returns VK_ERROR_DEVICE_LOST (the projector then counts as lost)
  kUpdate,            ///< update::apply throws facet::Error after its rules ran, before it returns
  kRecognition,       ///< recog::Recognizer::recognize throws facet::Error
  kRegistration,      ///< registration::registerView throws facet::Error
  kFileWrite,         ///< a file write fails as on a full disk (every JSON and PNG file facet writes)
  /// The process is killed (SIGKILL) at a step of an atomic file write, as a power cut or `kill -9`
  /// would end it. Each write counts four steps: 1 the temporary file opened, 2 half of it written,
  /// 3 all of it written and synced, 4 renamed over the old file.
  kWriteKill,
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
/// For the file sites: trip(site) for a write to `path` (counted only where FACET_FAULT_PATH, if
/// set, is part of the path).
bool tripWrite(Site site, const char* path);
/// For kWriteKill: counts one step of a write to `path` and ends the process with SIGKILL when it
/// is the armed one.
void killPoint(const char* path);

}  // namespace facet::fault
