#include "facet/core/fault.hpp"

#include <fmt/format.h>
#include <signal.h>

#include <array>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <sstream>
#include <string>

#include "facet/core/error.hpp"

namespace facet::fault {
namespace {

constexpr std::size_t kSites = 9;
constexpr Site kAllSites[kSites] = {Site::kVulkanAllocation, Site::kVulkanSubmission, Site::kReconstruction,
                                    Site::kVulkanDeviceLost, Site::kUpdate,           Site::kRecognition,
                                    Site::kRegistration,     Site::kFileWrite,        Site::kWriteKill};

struct SiteState {
  std::atomic<std::uint64_t> countdown{0};  // 0: disarmed; else calls left until the failing one
  std::atomic<std::uint64_t> injected{0};
};

std::array<SiteState, kSites>& sites() {
  static std::array<SiteState, kSites> s;
  return s;
}

SiteState& at(Site site) { return sites()[static_cast<std::size_t>(site)]; }

// FACET_FAULT, read once before the first call of any site counts.
void armFromEnvironment() {
  static std::once_flag once;
  static std::string error;
  std::call_once(once, [] {
    const char* spec = std::getenv("FACET_FAULT");
    if (spec == nullptr || *spec == 0) return;
    std::stringstream in(spec);
    for (std::string item; std::getline(in, item, ',');) {
      const std::size_t colon = item.find(':');
      const std::string name = item.substr(0, colon);
      const Site* site = nullptr;
      for (const Site& s : kAllSites) {
        if (name == toString(s)) site = &s;
      }
      char* end = nullptr;
      const unsigned long long n = colon == std::string::npos ? 0 : std::strtoull(item.c_str() + colon + 1, &end, 10);
      if (site == nullptr || n == 0 || end == nullptr || *end != 0) {
        error = fmt::format(
            "FACET_FAULT: '{}' is not site:n with n >= 1 (sites: vulkan-allocation, vulkan-submission, "
            "reconstruction, vulkan-device-lost, update, recognition, registration, file-write, write-kill)",
            item);
        return;
      }
      failNth(*site, n);
    }
  });
  if (!error.empty()) throw Error(error, ErrorCode::kInvalidArgument);
}

}  // namespace

void failNth(Site site, std::uint64_t n) { at(site).countdown.store(n, std::memory_order_relaxed); }

void clear() {
  for (auto& s : sites()) s.countdown.store(0, std::memory_order_relaxed);
}

std::uint64_t injected(Site site) { return at(site).injected.load(std::memory_order_relaxed); }

const char* toString(Site site) {
  switch (site) {
    case Site::kVulkanAllocation:
      return "vulkan-allocation";
    case Site::kVulkanSubmission:
      return "vulkan-submission";
    case Site::kReconstruction:
      return "reconstruction";
    case Site::kVulkanDeviceLost:
      return "vulkan-device-lost";
    case Site::kUpdate:
      return "update";
    case Site::kRecognition:
      return "recognition";
    case Site::kRegistration:
      return "registration";
    case Site::kFileWrite:
      return "file-write";
    case Site::kWriteKill:
      return "write-kill";
  }
  return "unknown";
}

bool trip(Site site) {
  armFromEnvironment();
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

bool tripWrite(Site site, const char* path) {
  const char* only = std::getenv("FACET_FAULT_PATH");
  if (only != nullptr && *only != 0 && std::strstr(path, only) == nullptr) return false;
  return trip(site);
}

void killPoint(const char* path) {
  if (tripWrite(Site::kWriteKill, path)) ::raise(SIGKILL);
}

}  // namespace facet::fault
