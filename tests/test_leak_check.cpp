// LeakSanitizer is on for every test binary under the sanitize preset (CMakePresets.json): a deliberate
// leak must be found. Linked into the binaries without Vulkan (test_leak_check_vulkan.cpp is the one
// with it); without the sanitizers it says so and skips.
#include <gtest/gtest.h>

#include <cstdlib>

#include "leak_check.hpp"

namespace {

TEST(LeakSanitizer, IsOnAndFindsADeliberateLeak) {
#ifndef FACET_SANITIZED
  GTEST_SKIP() << "built without the sanitizers (the sanitize preset runs this)";
#else
  const int leaks = facet::testing::leakCheckWithOneHiddenBlock();
  EXPECT_EQ(leaks, 1) << "LeakSanitizer found no leak: detect_leaks is off for this binary (ASAN_OPTIONS="
                      << (std::getenv("ASAN_OPTIONS") ? std::getenv("ASAN_OPTIONS") : "unset") << ")";
#endif
}

}  // namespace
