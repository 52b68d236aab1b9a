#include "facet/core/fault.hpp"

#include <array>
#include <atomic>

namespace facet::fault {
namespace {

constexpr std::size_t kSites = 4;

struct SiteState {
  std::atomic<std::uint64_t> countdown{0};  // 0: disarmed; else calls left until the failing one
  std::atomic<std::uint64_t> injected{0};
};

std::array<SiteState, kSites>& sites() {
  static std::array<SiteState, kSites> s;
  return s;
}

SiteState& at(Site site) { return sites()[static_cast<std::size_t>(site)]; }

}  // namespace

void failNth(Site site, std::uint64_t n) { at(site).countdown.store(n, std::memory_order_relaxed); }

void clear() {
  for (auto& s : sites()) s.countdown.store(0, std::memory_order_relaxed);
}

std::uint64_t injected(Site site) { return at(site).injected.load(std::memory_order_relaxed); }

const char* toString(Site site) {
  switch (site) {
    case Site::kVulkanAllocation: return "vulkan-allocation";
    case Site::kVulkanSubmission: return "vulkan-submission";
    case Site::kReconstruction: return "reconstruction";
    case Site::kVulkanDeviceLost: return "vulkan-device-lost";
  }
  return "unknown";
}

bool trip(Site site) {
  SiteState& s = at(site);
  std::uint64_t left = s.countdown.load(std::memory_order_relaxed);
  while (left != 0) {
    if (s.countdown.compare_exchange_weak(left, left - 1, std::memory_order_relaxed)) {
      if (left != 1) return false;
      s.injected.fetch_add(1, std::memory_order_relaxed);
      return true;
    }
  }
  return false;
}

}  // namespace facet::fault
