// LeakSanitizer is on for every test binary under the sanitize preset (CMakePresets.json): a deliberate
// leak must be found. Linked into the binaries without Vulkan (test_leak_check_vulkan.cpp is the one
// with it); without the sanitizers it says so and skips.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>

#ifdef FACET_SANITIZED
#include <sanitizer/lsan_interface.h>
#endif

namespace {

TEST(LeakSanitizer, IsOnAndFindsADeliberateLeak) {
#ifndef FACET_SANITIZED
  GTEST_SKIP() << "built without the sanitizers (the sanitize preset runs this)";
#else
  // Hide the only pointer to a block (LSan scans memory for pointers), ask for a leak check, then
  // un-hide and free it, so that the check at exit stays clean.
  constexpr std::uintptr_t kMask = 0x5a5a5a5a5a5a5a5aull;
  volatile std::uintptr_t hidden = reinterpret_cast<std::uintptr_t>(new int[64]) ^ kMask;
  const int leaks = __lsan_do_recoverable_leak_check();
  delete[] reinterpret_cast<int*>(hidden ^ kMask);
  EXPECT_EQ(leaks, 1) << "LeakSanitizer found no leak: detect_leaks is off for this binary (ASAN_OPTIONS="
                      << (std::getenv("ASAN_OPTIONS") ? std::getenv("ASAN_OPTIONS") : "unset") << ")";
#endif
}

}  // namespace
