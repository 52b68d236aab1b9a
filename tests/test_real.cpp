// The change rules on real sensor data (../shared/data/real/, see its README): what a correct
// pipeline reports on each pair. Skips with a message where the folder is absent.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>

#include "facet/change/change.hpp"
#include "facet/gpu/projector.hpp"
#include "facet/recon/io.hpp"
#include "facet/recon/reconstruct.hpp"

namespace facet {
namespace {

std::filesystem::path realDir() { return std::filesystem::path(FACET_SHARED_DATA_DIR) / "real"; }

#define SKIP_WITHOUT(file)                                                                               \
  if (!std::filesystem::exists(realDir() / (file))) {                                                    \
    GTEST_SKIP() << "real data not found: " << (realDir() / (file)).string() << " (../shared/data/real/)"; \
  }

gpu::Projector& projector() {
  static gpu::Projector p(gpu::ProjectorOptions{"", true});
  return p;
}

// What `facet classify --intrinsics K --size WxH` uses: the N10's nominal limits around the given camera.
sensor::SensorConfig sensorFor(const recon::PinholeIntrinsics& K, int width, int height, double range_max_m) {
  sensor::SensorConfig config = sensor::nominalEnsensoN10();
  config.camera.left = {width, height, K.fx, K.fy, K.cx, K.cy};
  config.limits.range_min_m = 0.2;
  config.limits.range_max_m = range_max_m;
  config.limits.stereo_check = false;  // one depth image, no stereo pair to check against
  return config;
}

change::ChangeSet classify(const brep::BRep& world, const brep::BRep& current, const sensor::SensorConfig& config) {
  const auto [pw, pc] = projector().projectPair(world, current, config.camera, Eigen::Isometry3d::Identity(), config.limits);
  change::ChangeSet c = change::ChangeDetector().classify(world, current, pw, pc);
  const auto messages = projector().validationMessages();
  EXPECT_TRUE(messages.empty()) << messages.front();
  return c;
}

std::string counts(const change::ChangeSet& c) {
  return fmt::format("{} added, {} validated, {} removed, {} occluded, {} explained", c.added.size(), c.validated.size(),
                     c.removed.size(), c.occluded.size(), c.explained.size());
}

// ---- The tote, empty and full (one fixed camera) ----------------------------------------------------

struct ToteView {
  recon::DepthImage16 depth;
  recon::ReconstructResult recon;
};

struct Tote {
  recon::PinholeIntrinsics K;
  ToteView empty, full;
  sensor::SensorConfig config;
};

const Tote& tote() {
  static const Tote t = [] {
    Tote out;
    const auto dir = realDir() / "tote_suction";
    out.K = recon::loadIntrinsics(dir / "intrinsics.txt");
    for (auto [view, name] : {std::pair{&out.empty, "empty"}, std::pair{&out.full, "full"}}) {
      view->depth = recon::loadDepthPng(dir / fmt::format("{}.depth.png", name));
      const recon::OrganizedCloud cloud =
          recon::cloudFromDepth(view->depth.data, view->depth.width, view->depth.height, out.K, 0.0001);
      view->recon = recon::reconstruct(cloud);
    }
    out.config = sensorFor(out.K, out.empty.depth.width, out.empty.depth.height, 1.4);
    return out;
  }();
  return t;
}

// Ground truth from the raw depth images, not from the classifier: a face of the full tote is an
// object's when, over its pixels, the empty tote lies clearly behind it (median difference > 15 mm).
bool isObjectFace(const Tote& t, brep::FaceId id) {
  std::vector<double> diff_m;
  const auto& labels = t.full.recon.labels;
  for (std::size_t k = 0; k < labels.size(); ++k) {
    if (labels[k] != id || t.empty.depth.data[k] == 0 || t.full.depth.data[k] == 0) continue;
    diff_m.push_back(1e-4 * (static_cast<double>(t.empty.depth.data[k]) - static_cast<double>(t.full.depth.data[k])));
  }
  if (diff_m.empty()) return false;
  std::nth_element(diff_m.begin(), diff_m.begin() + static_cast<std::ptrdiff_t>(diff_m.size() / 2), diff_m.end());
  return diff_m[diff_m.size() / 2] > 0.015;
}

TEST(RealTote, ObjectsOnlyAddedRemoveNothing) {
  SKIP_WITHOUT("tote_suction/empty.depth.png");
  const Tote& t = tote();
  const change::ChangeSet c = classify(t.empty.recon.brep, t.full.recon.brep, t.config);
  fmt::print("tote empty -> full: {} world faces, {} current faces: {}\n", t.empty.recon.brep.faces().size(),
             t.full.recon.brep.faces().size(), counts(c));
  EXPECT_TRUE(c.removed.empty()) << c.removed.size() << " faces removed, first " << c.removed.front();
  EXPECT_GT(c.added.size(), 20u) << "the objects must be added";
  EXPECT_GT(c.validated.size(), 3u) << "the tote walls are measured where they were";
}

TEST(RealTote, ObjectsTakenOutAreRemovedOnlyWhereSeenThrough) {
  SKIP_WITHOUT("tote_suction/empty.depth.png");
  const Tote& t = tote();
  const brep::BRep& world = t.full.recon.brep;
  const change::ChangeSet c = classify(world, t.empty.recon.brep, t.config);
  fmt::print("tote full -> empty: {} world faces, {} current faces: {}\n", world.faces().size(),
             t.empty.recon.brep.faces().size(), counts(c));
  std::size_t object_faces = 0;
  for (const auto& f : world.faces()) object_faces += isObjectFace(t, f.id) ? 1 : 0;
  for (brep::FaceId r : c.removed) {
    const change::WorldEvidence& e = c.world[static_cast<std::size_t>(world.findFace(r))];
    EXPECT_GE(2 * e.behind, e.measurable) << "face " << r << " removed but seen through on only " << e.behind << " of "
                                          << e.measurable << " measurable pixels";
    EXPECT_TRUE(isObjectFace(t, r)) << "face " << r << " removed, but the empty tote is measured at its depth";
  }
  fmt::print("  {} of {} object faces (by the raw depth images) removed\n", c.removed.size(), object_faces);
  EXPECT_GE(2 * c.removed.size(), object_faces) << "most faces of the objects taken out must be removed";
}

// ---- The same view cut into different patches ------------------------------------------------------

// A second reconstruction with other cells and thresholds, so the patches differ from the first.
recon::ReconstructParams otherCut() {
  recon::ReconstructParams p;
  p.segmentation.cell_size_px = 6;
  p.segmentation.min_segment_px = 200;
  p.segmentation.grow_angle_max_rad = 0.17;
  p.segmentation.pixel_dist_max_sigma = 2.5;
  p.faces.simplify_tol_m = 0.004;
  return p;
}

class RealRecut : public ::testing::TestWithParam<const char*> {};

TEST_P(RealRecut, TwoCutsOfOneViewRemoveNothing) {
  SKIP_WITHOUT(GetParam());
  const recon::OrganizedCloud cloud = recon::loadPcd(realDir() / GetParam());
  const recon::PinholeIntrinsics K = recon::estimateIntrinsics(cloud);
  const sensor::SensorConfig config = sensorFor(K, cloud.width, cloud.height, 5.0);
  const brep::BRep a = recon::reconstruct(cloud).brep;
  const brep::BRep b = recon::reconstruct(cloud, otherCut()).brep;
  ASSERT_GT(a.faces().size(), 3u);
  for (const auto& [world, current, name] : {std::tuple{&a, &b, "default -> other cut"}, std::tuple{&b, &a, "other cut -> default"}}) {
    const change::ChangeSet c = classify(*world, *current, config);
    fmt::print("{} {}: {} world faces, {} current faces: {}\n", GetParam(), name, world->faces().size(),
               current->faces().size(), counts(c));
    EXPECT_TRUE(c.removed.empty()) << name << ": " << c.removed.size() << " faces removed, first " << c.removed.front();
    // Surfaces both cuts have (pixels at the same depth) must be recognised as the same, not added.
    std::size_t same_px = 0, same_px_added = 0;
    for (const auto& e : c.current) same_px += e.same;
    for (brep::FaceId g : c.added) same_px_added += c.current[static_cast<std::size_t>(current->findFace(g))].same;
    EXPECT_LE(10 * same_px_added, same_px) << name << ": " << same_px_added << " of " << same_px
                                           << " pixels of surfaces both cuts have were added again";
  }
}

INSTANTIATE_TEST_SUITE_P(Clouds, RealRecut,
                         ::testing::Values("laptop_box_floor_0.pcd", "laptop_box_floor_1.pcd", "table_mug_stereo.pcd"),
                         [](const ::testing::TestParamInfo<const char*>& param) {
                           const std::string name = param.param;
                           return name.substr(0, name.find('.'));
                         });

}  // namespace
}  // namespace facet
