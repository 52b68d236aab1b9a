// LeakSanitizer in a binary that uses Vulkan (the sanitize preset runs every test binary with
// detect_leaks=1). A Vulkan context is opened, used and closed first, so the loader has loaded and
// unloaded the driver: with the driver kept loaded (src/gpu/pin_modules.cpp) the check then finds
// nothing, and a deliberate leak is still found. Without the pinning, the driver's caches show up as
// leaks from "<unknown module>" and the first check fails.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>

#include "facet/brep/shapes.hpp"
#include "facet/gpu/projector.hpp"
#include "facet/sensor/camera.hpp"

#include "leak_check.hpp"

namespace {

using namespace facet;

TEST(LeakSanitizer, FindsADeliberateLeakAndNothingElseAfterVulkanWasUsed) {
#ifndef FACET_SANITIZED
  GTEST_SKIP() << "built without the sanitizers (the sanitize preset runs this)";
#else
  {
    const sensor::SensorConfig config = sensor::nominalEnsensoN10();
    const brep::BRep scene = brep::BRep::build(brep::shapes::box({0.2, 0.2, 0.2}));
    const auto projector = gpu::makeProjector({.validation = true});
    ASSERT_EQ(projector->backend(), gpu::Backend::kVulkan);
    const scene::Projection p =
        projector->project(scene, config.camera, sensor::lookAt({0.1, -0.6, 0.7}, {0, 0, 0}), config.limits);
    ASSERT_NE(std::count_if(p.face_id.begin(), p.face_id.end(), [](brep::FaceId f) { return f != brep::kNoFace; }), 0);
  }
  EXPECT_EQ(__lsan_do_recoverable_leak_check(), 0)
      << "LeakSanitizer reports leaks after a Vulkan context was closed (see the report above)";

  const int leaks = facet::testing::leakCheckWithOneHiddenBlock();
  EXPECT_EQ(leaks, 1) << "LeakSanitizer found no leak: detect_leaks is off for this binary (ASAN_OPTIONS="
                      << (std::getenv("ASAN_OPTIONS") ? std::getenv("ASAN_OPTIONS") : "unset") << ")";
#endif
}

}  // namespace
