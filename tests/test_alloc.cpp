// Heap allocations per view after warm-up, counted by the replacement of the global operator new
// linked into this binary (alloc_count.cpp). A view here is what SceneTracker::integrate does with
// it: projectPair of the world (unchanged) and of a new current model into kept projections, then
// classify into a kept ChangeSet, from alternating poses.
//
// What is counted: C++ heap allocations (operator new) on every thread. Not counted: malloc of C
// libraries (Mesa's lavapipe, the Vulkan loader, the GLU tessellator). The validation layer is C++
// and allocates inside vkCmd* calls, so the counting projector runs without it; the same views run
// validated in ValidatedViewsAreSilent.
#include <gtest/gtest.h>

#include <array>
#include <cstdlib>

#include "alloc_count.hpp"
#include "facet/change/change.hpp"
#include "facet/gpu/projector.hpp"
#include "projection_scenes.hpp"

namespace facet {
namespace {

struct Views {
  brep::BRep world = testing::boxGridScene(200);
  // New models in turn: built separately (each triangulated again by the projector; the table's
  // holes go through the tessellator).
  std::array<brep::BRep, 2> current{testing::boxGridScene(200, 0.002), testing::boxGridScene(200, 0.002)};
  // Models that η rejects on planes alone (turned 10° about (1, 1, 1), so every face's normal turns
  // by 8°, beyond η's 5°): no polygon overlap.
  std::array<brep::BRep, 2> moved;
  std::array<Eigen::Isometry3d, 2> poses{testing::lookAt({0.0, -0.55, 0.75}, {0, 0, 0}),
                                         testing::lookAt({0.08, -0.5, 0.7}, {0.02, 0, 0})};
  sensor::SensorConfig sensor = sensor::nominalEnsensoN10();
  scene::Projection pw, pc;
  change::ChangeDetector detector;
  change::ChangeSet changes;

  Views() {
    const Eigen::Isometry3d T(Eigen::AngleAxisd(0.1745, Eigen::Vector3d(1, 1, 1).normalized()));
    for (std::size_t k = 0; k < 2; ++k) moved[k] = testing::boxGridScene(200, 0.002).transformed(T);
  }

  // View v with the current models `models`: projection, then classification.
  void project(gpu::Projector& projector, const std::array<brep::BRep, 2>& models, std::size_t v) {
    projector.projectPair(world, models[v % 2], sensor.camera, poses[v % 2], sensor.limits, pw, pc);
  }
  void classify(const std::array<brep::BRep, 2>& models, std::size_t v) {
    detector.classify(world, models[v % 2], pw, pc, changes);
  }
};

#ifdef FACET_SANITIZED
constexpr bool kCounting = false;  // the sanitizers bring their own operator new; alloc_count.cpp steps aside
#else
constexpr bool kCounting = true;
#endif

TEST(Allocations, ValidatedViewsAreSilent) {
  Views views;
  gpu::VulkanProjector projector({.validation = true});
  for (std::size_t v = 0; v < 4; ++v) {
    for (const auto* models : {&views.current, &views.moved}) {
      views.project(projector, *models, v);
      views.classify(*models, v);
    }
  }
  EXPECT_TRUE(projector.validationMessages().empty()) << projector.validationMessages().front();
  EXPECT_GT(views.changes.world.size(), 0u);
}

TEST(Allocations, NonePerViewInProjectionAndInThePixelReduction) {
  if (!kCounting) GTEST_SKIP() << "built with the sanitizers, whose operator new replaces the counting one";
  unsetenv("FACET_VK_VALIDATION");  // the layer allocates in C++ (see the file comment)
  Views views;
  gpu::VulkanProjector projector({.validation = false});
  for (std::size_t v = 0; v < 4; ++v) {  // warm-up: images, buffers, scratch at their sizes
    for (const auto* models : {&views.current, &views.moved}) {
      views.project(projector, *models, v);
      views.classify(*models, v);
    }
  }
  std::uint64_t project = 0, classify_moved = 0, classify_matched = 0;
  for (std::size_t v = 0; v < 6; ++v) {
    std::uint64_t before = testing::allocations();
    views.project(projector, views.current, v);
    project += testing::allocations() - before;
    before = testing::allocations();
    views.classify(views.current, v);
    classify_matched += testing::allocations() - before;
    before = testing::allocations();
    views.project(projector, views.moved, v);
    project += testing::allocations() - before;
    before = testing::allocations();
    views.classify(views.moved, v);
    classify_moved += testing::allocations() - before;
    ASSERT_FALSE(views.changes.added.empty());  // the moved boxes are new: the view was classified
  }
  EXPECT_EQ(project, 0u) << "projectPair allocated on the heap in 12 views after warm-up";
  EXPECT_EQ(classify_moved, 0u) << "classify allocated on the heap in 6 views whose η needs no polygon overlap";
  // η's overlap (brep::intersectionArea on per-thread polygons) allocates nothing once warm.
  EXPECT_EQ(classify_matched, 0u) << "classify allocated on the heap in 6 views matched through η's polygon overlap";
}

}  // namespace
}  // namespace facet
