// The change rules on real sensor data (../shared/data/real/, see its README): what a correct
// pipeline reports on each pair. Skips with a message where the folder is absent.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <filesystem>
#include <numbers>
#include <optional>
#include <random>

#include "facet/brep/io.hpp"
#include "facet/change/change.hpp"
#include "facet/core/error.hpp"
#include "facet/gpu/projector.hpp"
#include "facet/recon/io.hpp"
#include "facet/recon/reconstruct.hpp"
#include "facet/registration/registration.hpp"
#include "facet/tracker/sequence.hpp"
#include "facet/tracker/tracker.hpp"
#include "test_util.hpp"

namespace facet {
namespace {

std::filesystem::path realDir() { return std::filesystem::path(FACET_SHARED_DATA_DIR) / "real"; }

#define SKIP_WITHOUT(file) FACET_SKIP_WITHOUT_DATA(realDir() / (file))

gpu::Projector& projector() {
  static gpu::VulkanProjector p({.validation = true});
  return p;
}

// What `facet classify --intrinsics K --size WxH` uses: the N10's nominal limits around the given camera.
sensor::SensorConfig sensorFor(const sensor::PinholeCamera& K, int width, int height, double range_max_m) {
  sensor::SensorConfig config = sensor::nominalEnsensoN10();
  sensor::PinholeCamera camera = K;
  camera.width = width;
  camera.height = height;
  config.camera = sensor::StereoCamera::rectified(camera, config.camera.baseline_m());
  config.limits.range_min_m = 0.2;
  config.limits.range_max_m = range_max_m;
  config.limits.stereo_check = false;  // one depth image, no stereo pair to check against
  return config;
}

change::ChangeSet classify(const brep::BRep& world, const brep::BRep& current, const sensor::SensorConfig& config) {
  const auto [pw, pc] =
      projector().projectPair(world, current, config.camera, Eigen::Isometry3d::Identity(), config.limits);
  change::ChangeSet c = change::ChangeDetector().classify(world, current, pw, pc);
  const auto messages = projector().validationMessages();
  EXPECT_TRUE(messages.empty()) << messages.front();
  return c;
}

// The same with the view's measured depth (its cloud) as the world faces' evidence.
change::ChangeSet classifyMeasured(const brep::BRep& world, const brep::BRep& current,
                                   const sensor::SensorConfig& config, const recon::OrganizedCloud& view) {
  const auto [pw, pc] =
      projector().projectPair(world, current, config.camera, Eigen::Isometry3d::Identity(), config.limits);
  std::vector<float> depth;
  recon::depthOf(view, depth);
  change::ChangeSet c;
  change::ChangeDetector().classify(world, current, pw, pc, depth, c);
  const auto messages = projector().validationMessages();
  EXPECT_TRUE(messages.empty()) << messages.front();
  return c;
}

std::string counts(const change::ChangeSet& c) {
  return fmt::format("{} added, {} validated, {} removed, {} occluded, {} explained", c.added.size(),
                     c.validated.size(), c.removed.size(), c.occluded.size(), c.explained.size());
}

std::string evidenceOf(const change::ChangeSet& c, const brep::BRep& world, brep::FaceId id) {
  const change::WorldEvidence& e = c.world[static_cast<std::size_t>(world.findFace(id))];
  return fmt::format("measurable {} same {} behind {} front {} missing {}", e.measurable, e.same, e.behind, e.front,
                     e.missing);
}

// ---- The tote, empty and full (one fixed camera) ----------------------------------------------------

struct ToteView {
  recon::DepthImage16 depth;
  recon::ReconstructResult recon;
};

struct Tote {
  sensor::PinholeCamera K;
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

// Ground truth from the raw depth images, not from the classifier: over a face's pixels in `labels`
// (a face-ID image of the full view), the empty tote lies clearly behind it (an object's face: median
// difference > 15 mm), at its depth (a tote face: within 7 mm), or it cannot be told (no pixel
// measured in both images, or in between).
enum class Owner { kObject, kTote, kUnknown };

// Median of (full - empty) raw depth over a face's pixels in `labels` (a face-ID image), over pixels
// measured in both images; nullopt under 30 such pixels.
std::optional<double> medianDepthChange(const Tote& t, const std::vector<brep::FaceId>& labels, brep::FaceId id) {
  std::vector<double> diff_m;
  for (std::size_t k = 0; k < labels.size(); ++k) {
    if (labels[k] != id || t.empty.depth.data[k] == 0 || t.full.depth.data[k] == 0) continue;
    diff_m.push_back(1e-4 * (static_cast<double>(t.full.depth.data[k]) - static_cast<double>(t.empty.depth.data[k])));
  }
  if (diff_m.size() < 30) return std::nullopt;
  std::nth_element(diff_m.begin(), diff_m.begin() + static_cast<std::ptrdiff_t>(diff_m.size() / 2), diff_m.end());
  return diff_m[diff_m.size() / 2];
}

Owner ownerOf(const Tote& t, const std::vector<brep::FaceId>& labels, brep::FaceId id) {
  const std::optional<double> change_m = medianDepthChange(t, labels, id);
  if (!change_m) return Owner::kUnknown;
  const double median_m = -*change_m;  // the empty tote behind the face: > 0
  return median_m > 0.015 ? Owner::kObject : std::abs(median_m) <= 0.007 ? Owner::kTote : Owner::kUnknown;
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

// The same pair with the full view's depth image as evidence of presence. Nothing may be removed,
// and the measurement validates at least what C does, among them walls that C alone leaves occluded.
// The truth is taken from the raw depth images: a face measured within 7 mm of its depth on its
// pixels (median) is there. (The images do not bear out the data README's "the tote did not change"
// everywhere: at the far end the empty tote's two stacking lugs, see empty.color.png, are not in the
// full image, which measures the wall 12-35 mm behind where they were. Those faces are not removed
// here either: the full view's reconstruction has no surface behind most of their pixels.)
TEST(RealTote, WithTheMeasuredDepthNothingIsRemovedAndMoreWallsAreValidated) {
  SKIP_WITHOUT("tote_suction/full.depth.png");
  const Tote& t = tote();
  const recon::OrganizedCloud full =
      recon::cloudFromDepth(t.full.depth.data, t.full.depth.width, t.full.depth.height, t.K, 0.0001);
  const brep::BRep& world = t.empty.recon.brep;
  const change::ChangeSet by_c = classify(world, t.full.recon.brep, t.config);
  const change::ChangeSet c = classifyMeasured(world, t.full.recon.brep, t.config, full);
  fmt::print("tote empty -> full, the full depth image as evidence: {} (C alone: {})\n", counts(c), counts(by_c));
  EXPECT_TRUE(c.removed.empty()) << c.removed.size() << " faces removed, first " << c.removed.front();
  EXPECT_TRUE(c.superseded.empty()) << "an unchanged tote fits both reconstructions alike: " << c.superseded.size()
                                    << " faces superseded, first " << c.superseded.front();
  std::size_t at_depth = 0, at_depth_validated = 0, at_depth_validated_by_c = 0;
  for (const auto& f : world.faces()) {
    const std::optional<double> back = medianDepthChange(t, t.empty.recon.labels, f.id);
    if (!back || std::abs(*back) > 0.007) continue;
    ++at_depth;
    at_depth_validated += std::find(c.validated.begin(), c.validated.end(), f.id) != c.validated.end() ? 1 : 0;
    at_depth_validated_by_c +=
        std::find(by_c.validated.begin(), by_c.validated.end(), f.id) != by_c.validated.end() ? 1 : 0;
  }
  fmt::print("  faces the full image measures at their depth: {}, validated {} (C alone {})\n", at_depth,
             at_depth_validated, at_depth_validated_by_c);
  EXPECT_GE(at_depth_validated, at_depth_validated_by_c);
  EXPECT_GT(at_depth_validated, at_depth_validated_by_c) << "the measurement validates walls C left out";
  EXPECT_GT(c.added.size(), 20u) << "the objects must be added";
}

TEST(RealTote, ObjectsTakenOutAreRemovedOnlyWhereSeenThrough) {
  SKIP_WITHOUT("tote_suction/empty.depth.png");
  const Tote& t = tote();
  const brep::BRep& world = t.full.recon.brep;
  const change::ChangeSet c = classify(world, t.empty.recon.brep, t.config);
  fmt::print("tote full -> empty: {} world faces, {} current faces: {}\n", world.faces().size(),
             t.empty.recon.brep.faces().size(), counts(c));
  std::size_t object_faces = 0;
  for (const auto& f : world.faces()) object_faces += ownerOf(t, t.full.recon.labels, f.id) == Owner::kObject ? 1 : 0;
  for (brep::FaceId r : c.removed) {
    const change::WorldEvidence& e = c.world[static_cast<std::size_t>(world.findFace(r))];
    EXPECT_GE(2 * e.behind, e.measurable) << "face " << r << " removed but seen through on only " << e.behind << " of "
                                          << e.measurable << " measurable pixels";
    EXPECT_NE(ownerOf(t, t.full.recon.labels, r), Owner::kTote)
        << "face " << r << " removed, but the empty tote is measured at its depth";
  }
  fmt::print("  {} of {} object faces (by the raw depth images) removed\n", c.removed.size(), object_faces);
  EXPECT_GE(2 * c.removed.size(), object_faces) << "most faces of the objects taken out must be removed";
}

// The whole update on real data: empty, then full (nothing deleted, the walls merged), then empty
// again (only faces of the objects deleted, by either rule).
TEST(RealTote, TrackerKeepsTheToteAndDeletesOnlyObjects) {
  SKIP_WITHOUT("tote_suction/empty.depth.png");
  const Tote& t = tote();
  TrackerConfig config;
  config.sensor = t.config;
  config.projector.validation = true;
  SceneTracker tracker(config);
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  const ViewReport v0 = tracker.integrate(t.empty.recon.brep, I);
  const brep::BRep empty_world = tracker.world();
  const ViewReport v1 = tracker.integrate(t.full.recon.brep, I);
  fmt::print("tracker, tote empty -> full: {}; {} deleted, {} merged, world {} -> {} faces\n", counts(v1.changes),
             v1.update.deleted.size(), v1.update.merged.size(), v0.world_faces, v1.world_faces);
  for (const auto& d : v1.update.deleted) {
    EXPECT_EQ(d.rule, update::DeletionRule::kMerged)
        << "face " << d.face << " deleted by " << update::toString(d.rule) << " although nothing was taken out";
  }
  EXPECT_TRUE(tracker.world().validate().empty());
  // Every surface of the empty tote is still in the world: its pixels are covered as before.
  const auto [before, after] =
      projector().projectPair(empty_world, tracker.world(), t.config.camera, I, t.config.limits);
  std::size_t covered_before = 0, covered_after = 0;
  for (std::size_t k = 0; k < before.face_id.size(); ++k) {
    if (before.face_id[k] == brep::kNoFace) continue;
    ++covered_before;
    covered_after += after.face_id[k] != brep::kNoFace && after.depth_m[k] <= before.depth_m[k] + 0.01f ? 1 : 0;
  }
  EXPECT_GE(static_cast<double>(covered_after), 0.99 * static_cast<double>(covered_before));

  const brep::BRep full_world = tracker.world();
  const scene::Projection full_labels = projector().project(full_world, t.config.camera, I, t.config.limits);
  const ViewReport v2 = tracker.integrate(t.empty.recon.brep, I);
  fmt::print("tracker, tote full -> empty: {}; {} deleted, world {} faces\n", counts(v2.changes),
             v2.update.deleted.size(), v2.world_faces);
  std::size_t deleted_objects = 0, closure_tote = 0, companion_tote = 0;
  for (const auto& d : v2.update.deleted) {
    if (d.rule == update::DeletionRule::kMerged) continue;
    const Owner owner = ownerOf(t, full_labels.face_id, d.face);
    // The full view's faces came in one update and its objects' faces go now, so the tote's walls
    // beside them are candidates for the companions rule (D_C). None may go so.
    companion_tote += d.rule == update::DeletionRule::kCompanion && owner == Owner::kTote ? 1 : 0;
    const bool in_removed =
        std::find(v2.changes.removed.begin(), v2.changes.removed.end(), d.face) != v2.changes.removed.end();
    // R itself must hold only what the view looked through.
    if (in_removed) {
      EXPECT_NE(owner, Owner::kTote) << "tote face " << d.face << " removed; "
                                     << evidenceOf(v2.changes, full_world, d.face);
    }
    if (!in_removed && owner == Owner::kTote) {
      ++closure_tote;
      fmt::print("  tote face {} deleted by the neighbour closure ({})\n", d.face,
                 evidenceOf(v2.changes, full_world, d.face));
    }
    deleted_objects += owner == Owner::kObject ? 1 : 0;
  }
  EXPECT_GT(deleted_objects, 5u) << "the objects taken out must be deleted";
  // Known weakness: without a working surface or hypotheses, D_H̄ walks from an object into a tote
  // face the empty view did not measure. Guarded at today's count.
  EXPECT_LE(closure_tote, 1u);
  EXPECT_EQ(companion_tote, 0u) << "tote faces deleted as companions of the objects";
  // ... although some tote faces this view looks at show no return at all, D_C's "measured nothing":
  // on real data that alone is no evidence of absence (its other guards keep them).
  std::size_t tote_nothing = 0;
  for (std::size_t f = 0; f < full_world.faces().size(); ++f) {
    const change::WorldEvidence& e = v2.changes.world[f];
    if (ownerOf(t, full_labels.face_id, e.id) != Owner::kTote || e.measurable < change::kNothingMeasuredPixelsMin ||
        e.missing < change::kNothingMeasuredShare * e.measurable)
      continue;
    ++tote_nothing;
    fmt::print("  tote face {} measured nothing on {} of its {} measurable pixels\n", e.id, e.missing, e.measurable);
  }
  EXPECT_GT(tote_nothing, 0u) << "the companions check above is only as strong as its candidates";
  EXPECT_TRUE(tracker.world().validate().empty());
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
  const sensor::PinholeCamera K = recon::estimateIntrinsics(cloud);
  const sensor::SensorConfig config = sensorFor(K, cloud.width, cloud.height, 5.0);
  const brep::BRep a = recon::reconstruct(cloud).brep;
  const brep::BRep b = recon::reconstruct(cloud, otherCut()).brep;
  ASSERT_GT(a.faces().size(), 3u);
  for (const auto& [world, current, name] :
       {std::tuple{&a, &b, "default -> other cut"}, std::tuple{&b, &a, "other cut -> default"}}) {
    const change::ChangeSet c = classify(*world, *current, config);
    fmt::print("{} {}: {} world faces, {} current faces: {}\n", GetParam(), name, world->faces().size(),
               current->faces().size(), counts(c));
    EXPECT_TRUE(c.removed.empty()) << name << ": " << c.removed.size() << " faces removed, first " << c.removed.front();
    // Surfaces both cuts have (pixels at the same depth) must be recognised as the same, not added.
    std::size_t same_px = 0, same_px_added = 0;
    for (const auto& e : c.current) same_px += e.same;
    for (brep::FaceId g : c.added) same_px_added += c.current[static_cast<std::size_t>(current->findFace(g))].same;
    EXPECT_LE(10 * same_px_added, same_px)
        << name << ": " << same_px_added << " of " << same_px << " pixels of surfaces both cuts have were added again";
    // With the cloud itself as the evidence: every world surface is measured where it is.
    const change::ChangeSet m = classifyMeasured(*world, *current, config, cloud);
    fmt::print("  with the measured depth: {}\n", counts(m));
    EXPECT_TRUE(m.removed.empty()) << name << " (measured): " << m.removed.size() << " faces removed, first "
                                   << m.removed.front();
    EXPECT_GE(m.validated.size(), c.validated.size()) << name << ": the measurement validates at least what C does";
    // S: both cuts fit the one measurement alike; on table_mug_stereo two world faces fit it worse
    // on a few pixels (about 150 of their 1,100 and 2,400), which is no cover for replacing them.
    for (const auto& e : m.world) {
      const auto& phi = m.params.phi;
      if (e.fit_pixels > 0 && e.partners.empty() && e.present &&
          e.fit_world_m > phi.supersede_fit_ratio * e.fit_current_m + phi.supersede_fit_margin_m * e.fit_pixels) {
        fmt::print(
            "  world face {} fits the measurement worse than C ({:.2f} vs {:.2f} mm) on {} of its {} measurable "
            "pixels\n",
            e.id, 1000 * e.fit_world_m / e.fit_pixels, 1000 * e.fit_current_m / e.fit_pixels, e.fit_pixels,
            e.measurable);
      }
    }
    EXPECT_TRUE(m.superseded.empty()) << name << ": " << m.superseded.size() << " faces superseded, first "
                                      << m.superseded.front();
  }
}

INSTANTIATE_TEST_SUITE_P(Clouds, RealRecut,
                         ::testing::Values("laptop_box_floor_0.pcd", "laptop_box_floor_1.pcd", "table_mug_stereo.pcd"),
                         [](const ::testing::TestParamInfo<const char*>& param) {
                           const std::string name = param.param;
                           return name.substr(0, name.find('.'));
                         });

// ---- Registration on real views ----------------------------------------------------------------

constexpr double kDeg = std::numbers::pi / 180.0;

// The pose a robot would report for a camera that is at the identity, off as testing::offsetPose says.
Eigen::Isometry3d offPose(const Eigen::Vector3d& axis, double rot_deg, const Eigen::Vector3d& dir, double trans_m) {
  return testing::offsetPose(Eigen::Isometry3d::Identity(), axis, rot_deg, dir, trans_m);
}

std::string describe(const registration::RegistrationResult& r) {
  return fmt::format(
      "correction {:.2f} mm / {:.3f}°, σ {:.2f} mm / {:.3f}°, {} of {} faces ({:.3f} of {:.3f} m²) matched, "
      "rms {:.2f} mm, {} axes, {:.2f} ms{}",
      r.translation_m * 1e3, r.rotation_deg, r.sigma.tail<3>().norm() * 1e3, r.sigma.head<3>().norm() / kDeg,
      r.matched_faces, r.current_faces, r.matched_area_m2, r.current_area_m2, r.rms_m * 1e3, r.constrained_axes, r.ms,
      r.refused ? "; refused: " + *r.refused : "");
}

// Median |z difference| between the pixels of `b` moved by T_a_b into frame a and the pixel of `a`
// they land on: an alignment measure from the raw clouds, independent of the B-Reps.
double medianDepthGap(const recon::OrganizedCloud& a, const recon::OrganizedCloud& b, const sensor::PinholeCamera& K,
                      const Eigen::Isometry3d& T_a_b) {
  std::vector<double> gaps;
  for (const Eigen::Vector3f& pb : b.points) {
    if (!recon::OrganizedCloud::valid(pb)) continue;
    const Eigen::Vector3d p = T_a_b * pb.cast<double>();
    const long u = std::lround(K.fx * p.x() / p.z() + K.cx), v = std::lround(K.fy * p.y() / p.z() + K.cy);
    if (p.z() <= 0 || u < 0 || v < 0 || u >= a.width || v >= a.height) continue;
    const Eigen::Vector3f& pa = a.at(static_cast<int>(u), static_cast<int>(v));
    if (recon::OrganizedCloud::valid(pa)) gaps.push_back(std::abs(static_cast<double>(pa.z()) - p.z()));
  }
  if (gaps.empty()) return 0.0;
  std::nth_element(gaps.begin(), gaps.begin() + static_cast<std::ptrdiff_t>(gaps.size() / 2), gaps.end());
  return gaps[gaps.size() / 2];
}

TEST(RealRegistration, TheLaptopFramesAreAlignedWhereTheSensorMovedAndNothingIsRemoved) {
  SKIP_WITHOUT("laptop_box_floor_1.pcd");
  const recon::OrganizedCloud c0 = recon::loadPcd(realDir() / "laptop_box_floor_0.pcd");
  const recon::OrganizedCloud c1 = recon::loadPcd(realDir() / "laptop_box_floor_1.pcd");
  const sensor::PinholeCamera K = recon::estimateIntrinsics(c0);
  const sensor::SensorConfig config = sensorFor(K, c0.width, c0.height, 5.0);
  const brep::BRep world = recon::reconstruct(c0).brep, current = recon::reconstruct(c1).brep;
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  const registration::RegistrationResult r = registration::registerView(world, current, I, {});
  fmt::print("laptop frame 1 onto frame 0: {}\n", describe(r));
  ASSERT_FALSE(r.refused) << *r.refused;
  EXPECT_GE(r.matched_area_m2, 0.5 * r.current_area_m2) << "the scene did not change: most of it must lie on the world";
  // The raw clouds agree better after the correction than at the pose the frames came with.
  const double gap_before = medianDepthGap(c0, c1, K, I), gap_after = medianDepthGap(c0, c1, K, r.correction);
  fmt::print("median depth gap of the raw clouds: {:.2f} mm at the identity, {:.2f} mm after registration\n",
             gap_before * 1e3, gap_after * 1e3);
  EXPECT_LT(gap_after, 0.75 * gap_before);
  const change::ChangeSet at_reported = classify(world, current, config);
  const brep::BRep moved = current.transformed(r.correction);
  const auto [pw, pc] = projector().projectPair(world, moved, config.camera, r.T_world_cam, config.limits);
  const change::ChangeSet corrected = change::ChangeDetector().classify(world, moved, pw, pc);
  fmt::print("laptop frame 1 onto frame 0 at the identity: {}\n  after registration: {}\n", counts(at_reported),
             counts(corrected));
  EXPECT_TRUE(corrected.removed.empty()) << corrected.removed.size() << " faces removed after registration";
  EXPECT_GE(corrected.validated.size(), at_reported.validated.size());
  // With frame 1's own depth as the evidence (the camera at the corrected pose): nothing removed either.
  std::vector<float> depth;
  recon::depthOf(c1, depth);
  change::ChangeSet measured;
  change::ChangeDetector().classify(world, moved, pw, pc, depth, measured);
  fmt::print("  after registration, frame 1's depth as the evidence: {}\n", counts(measured));
  EXPECT_TRUE(measured.removed.empty()) << measured.removed.size() << " faces removed with the measured depth";
}

// The empty tote seen through a pose that is off (a second cut of the same depth image, so the walls
// are patched differently): within the bound the registration brings it back; far off (the brief's
// pair of cameras 8 cm and 5° apart) it finds the offset and refuses the view.
TEST(RealRegistration, ToteOffByAFewMillimetresIsBroughtBackAndFarOffIsFoundAndRefused) {
  SKIP_WITHOUT("tote_suction/empty.depth.png");
  const Tote& t = tote();
  const recon::OrganizedCloud cloud =
      recon::cloudFromDepth(t.empty.depth.data, t.empty.depth.width, t.empty.depth.height, t.K, 0.0001);
  const brep::BRep recut = recon::reconstruct(cloud, otherCut()).brep;
  for (const auto& [axis, dir] : {std::pair{Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0)},
                                  std::pair{Eigen::Vector3d(0, 1, 1), Eigen::Vector3d(1, 0, 1)}}) {
    const Eigen::Isometry3d T_reported = offPose(axis, 0.5, dir, 0.005);
    const registration::RegistrationResult r =
        registration::registerView(t.empty.recon.brep, recut.transformed(T_reported), T_reported, {});
    const Eigen::Isometry3d left = r.T_world_cam;  // the truth is the identity
    const double t_mm = left.translation().norm() * 1e3, r_deg = Eigen::AngleAxisd(left.linear()).angle() / kDeg;
    fmt::print("tote recut, reported 5 mm / 0.5° off: {}; left {:.2f} mm / {:.3f}°\n", describe(r), t_mm, r_deg);
    ASSERT_FALSE(r.refused) << *r.refused;
    EXPECT_LE(t_mm, 1.0);
    EXPECT_LE(r_deg, 0.1);
  }
  const Eigen::Isometry3d far = offPose({1, 1, 0}, 5.0, {0, 1, 1}, 0.08);
  const registration::RegistrationResult r =
      registration::registerView(t.empty.recon.brep, recut.transformed(far), far, {});
  fmt::print("tote recut, reported 80 mm / 5° off: {}\n", describe(r));
  ASSERT_TRUE(r.refused) << "a view 8 cm / 5° off was accepted";
  EXPECT_NEAR(r.translation_m, 0.08, 0.01) << "the offset was not found";
  EXPECT_NEAR(r.rotation_deg, 5.0, 0.5);
}

// The tote pair (empty, then with objects) with the pose 10 mm / 1° off, through the tracker: objects were only added, so
// nothing may be removed, and the pose may not get worse. Without registration the classifier's own tolerances happen to absorb
// this error here (printed beside); the simulated views in test_registration are where it does not.
TEST(RealRegistration, ToteObjectsOnlyAddedWithThePoseOffRemoveNothing) {
  SKIP_WITHOUT("tote_suction/empty.depth.png");
  const Tote& t = tote();
  const Eigen::Isometry3d off = offPose({1, 0, 1}, 1.0, {1, 1, 0}, 0.01);
  for (const bool on : {true, false}) {
    TrackerConfig config;
    config.sensor = t.config;
    config.projector.validation = true;
    config.registration.enabled = on;
    SceneTracker tracker(config);
    tracker.integrate(t.empty.recon.brep, Eigen::Isometry3d::Identity());
    const ViewReport v = tracker.integrate(t.full.recon.brep.transformed(off), off);
    const Eigen::Isometry3d left = v.registration.T_world_cam;  // the truth is the identity
    fmt::print(
        "tracker, tote empty -> full, pose 10 mm / 1° off, registration {}: {}; {}; pose left {:.2f} mm / {:.3f}°\n",
        on ? "on" : "off", counts(v.changes), on ? describe(v.registration) : "-", left.translation().norm() * 1e3,
        Eigen::AngleAxisd(left.linear()).angle() / kDeg);
    EXPECT_TRUE(tracker.world().validate().empty());
    if (!on) continue;
    EXPECT_TRUE(v.changes.removed.empty())
        << v.changes.removed.size() << " faces removed although objects were only added";
    // Four grazing walls are all that fix the pose here (the floor is under the objects): the pose
    // comes back part of the way, never further off than it was reported.
    const double left_rad = Eigen::AngleAxisd(left.linear()).angle();
    EXPECT_LT(left.translation().norm(), 0.01);
    EXPECT_LT(left_rad, 1.0 * kDeg);
  }
}

// ---- the APC shelf: a real posed sequence (15 robot poses, RealSense SR300, nothing moves) -----------

struct ApcRun {
  std::vector<ViewReport> views;
  std::vector<std::size_t> world_faces_before;
  std::size_t invalid_after = 0;     // views after which the world failed validate()
  std::vector<std::string> refused;  // the registration's refusals (the view skipped, the world kept)
};

// The sequence through one tracker with calib/tracker_sr300.json, each pose composed with `noise`.
ApcRun runApc(const std::vector<Eigen::Isometry3d>& noise) {
  const sequence::Sequence seq = sequence::open(realDir() / "apc_shelf");
  TrackerConfig config =
      TrackerConfig::fromFile(std::filesystem::path(FACET_SOURCE_DIR) / "calib" / "tracker_sr300.json");
  sensor::PinholeCamera K = recon::loadIntrinsics(*seq.intrinsics);
  K.width = 640;
  K.height = 480;
  config.sensor.camera = sensor::StereoCamera::rectified(K, config.sensor.camera.baseline_m());
  config.projector.validation = true;
  SceneTracker tracker(config);
  ApcRun run;
  for (std::size_t k = 0; k < seq.views.size(); ++k) {
    const recon::OrganizedCloud cloud = sequence::loadCloud(seq.views[k], config.sensor.camera.left, 0.0001);
    run.world_faces_before.push_back(tracker.world().faces().size());
    const Eigen::Isometry3d T = noise.empty() ? seq.views[k].T_world_cam : seq.views[k].T_world_cam * noise[k];
    try {
      run.views.push_back(tracker.integrate(cloud, T));
    } catch (const Error& e) {
      if (e.code() != ErrorCode::kRefused) throw;
      run.refused.push_back(e.what());
      run.world_faces_before.pop_back();
    }
    run.invalid_after += tracker.world().validate().empty() ? 0 : 1;
  }
  return run;
}

std::size_t deletedOtherThanMerged(const ViewReport& v) {
  return static_cast<std::size_t>(
      std::count_if(v.update.deleted.begin(), v.update.deleted.end(),
                    [](const update::Deletion& d) { return d.rule != update::DeletionRule::kMerged; }));
}

// Every frame gives its planar surfaces as faces although three quarters of its pixels carry no depth
// (a grid of one-pixel holes from registering depth into the colour camera, and the shiny floor).
TEST(RealApcShelf, EveryFrameReconstructsItsSurfaces) {
  SKIP_WITHOUT("apc_shelf/frame-000014.depth.png");
  const sequence::Sequence seq = sequence::open(realDir() / "apc_shelf");
  ASSERT_EQ(seq.views.size(), 15u);
  const sensor::PinholeCamera K = [&] {
    sensor::PinholeCamera c = recon::loadIntrinsics(*seq.intrinsics);
    c.width = 640;
    c.height = 480;
    return c;
  }();
  for (const auto& view : seq.views) {
    const recon::OrganizedCloud cloud = sequence::loadCloud(view, K, 0.0001);
    const recon::ReconstructResult r = recon::reconstruct(cloud, {}, std::nullopt, view.T_world_cam);
    fmt::print(
        "{}: {} faces, coverage {:.1f} % of {} measured pixels ({:.1f} % of the image), {} holes bridged, dropped {} "
        "small\n",
        view.name, r.brep.faces().size(), 100.0 * r.coverage, r.measured_px,
        100.0 * static_cast<double>(r.measured_px) / (640.0 * 480.0), r.bridged_px, r.dropped_small);
    EXPECT_GE(r.brep.faces().size(), 6u) << view.name;
    EXPECT_GE(r.coverage, 0.35) << view.name;
    EXPECT_TRUE(r.brep.validate().empty()) << view.name;
  }
  // Without bridging the one-pixel holes the segmentation breaks every surface apart (the 0 faces).
  recon::ReconstructParams off;
  off.segmentation.bridge_gap_px = 0;
  const recon::ReconstructResult r0 = recon::reconstruct(sequence::loadCloud(seq.views[7], K, 0.0001), off);
  fmt::print("frame-000007 without bridging: {} faces, coverage {:.1f} %\n", r0.brep.faces().size(),
             100.0 * r0.coverage);
  EXPECT_LT(r0.brep.faces().size(), 6u);
}

// Nothing in the bin moves: no face may be deleted in any of the 15 views, none refused, the world
// valid after every view; the registration corrects the robot's pose errors (reported per view), and
// the world grows less once the bin has been seen from every side.
TEST(RealApcShelf, TheStaticSequenceDeletesNothing) {
  SKIP_WITHOUT("apc_shelf/frame-000014.depth.png");
  const ApcRun run = runApc({});
  EXPECT_TRUE(run.refused.empty()) << run.refused.front();
  ASSERT_EQ(run.views.size(), 15u);
  std::size_t grown_first = 0, grown_last = 0;
  for (std::size_t k = 0; k < run.views.size(); ++k) {
    const ViewReport& v = run.views[k];
    fmt::print(
        "view {:2}: C {} faces (coverage {:.0f} %), A {} V {} R {} O {}, deleted {}, world {} -> {}; registration "
        "{:.1f} mm "
        "{:.2f} deg (1 sigma {:.1f} mm {:.2f} deg); {:.0f} ms\n",
        v.view, v.current_faces, 100.0 * v.coverage, v.changes.added.size(), v.changes.validated.size(),
        v.changes.removed.size(), v.changes.occluded.size(), v.update.deleted.size(), run.world_faces_before[k],
        v.world_faces, v.registration.translation_m * 1e3, v.registration.rotation_deg,
        v.registration.sigma.tail<3>().norm() * 1e3, v.registration.sigma.head<3>().norm() / kDeg, v.timings.total_ms);
    EXPECT_GE(v.current_faces, 6u) << "view " << v.view;
    EXPECT_EQ(deletedOtherThanMerged(v), 0u) << "view " << v.view << ": a face deleted although nothing moved";
    EXPECT_TRUE(v.registration.used);
    if (k < 5) grown_first += v.world_faces - run.world_faces_before[k];
    if (k >= 10) grown_last += v.world_faces - run.world_faces_before[k];
  }
  EXPECT_EQ(run.invalid_after, 0u);
  fmt::print("world growth: views 1-5 {} faces, views 11-15 {} faces\n", grown_first, grown_last);
  EXPECT_LT(grown_last, grown_first) << "the world keeps growing as fast as at the start";
}

// The same with every reported pose perturbed further by a few millimetres and tenths of a degree
// (seeded): still nothing deleted.
TEST(RealApcShelf, PerturbedPosesStillDeleteNothing) {
  SKIP_WITHOUT("apc_shelf/frame-000014.depth.png");
  std::mt19937 rng(std::getenv("FACET_APC_SEED") != nullptr ? std::atoi(std::getenv("FACET_APC_SEED")) : 30);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<Eigen::Isometry3d> noise;
  for (int k = 0; k < 15; ++k) {
    const Eigen::Vector3d axis(n(rng), n(rng), n(rng)), dir(n(rng), n(rng), n(rng));
    noise.push_back(testing::offsetPose(Eigen::Isometry3d::Identity(), axis, 0.3 * std::abs(n(rng)) + 0.1, dir,
                                        0.002 + 0.002 * std::abs(n(rng))));
  }
  const ApcRun run = runApc(noise);
  std::size_t deleted = 0;
  for (const auto& v : run.views) {
    deleted += deletedOtherThanMerged(v);
    for (const auto& d : v.update.deleted) {
      fmt::print("  view {}: face {} deleted ({}); registration {:.1f} mm {:.2f} deg, 1 sigma {:.1f} mm {:.2f} deg\n",
                 v.view, d.face, update::toString(d.rule), v.registration.translation_m * 1e3,
                 v.registration.rotation_deg, v.registration.sigma.tail<3>().norm() * 1e3,
                 v.registration.sigma.head<3>().norm() / kDeg);
    }
  }
  fmt::print(
      "perturbed poses: {} deleted over {} views ({} refused by the registration, the world kept), final world {} "
      "faces\n",
      deleted, run.views.size(), run.refused.size(), run.views.back().world_faces);
  for (const auto& r : run.refused) fmt::print("  {}\n", r);
  EXPECT_EQ(deleted, 0u);
  EXPECT_LE(run.refused.size(), 2u) << "the registration lost the sequence";
  EXPECT_EQ(run.invalid_after, 0u);
}

// ---- the real pairs as two-view sequences through `facet track` ------------------------------------

// A sequence folder of two frames (copies of the pair, each at the identity pose) and the command's
// result.json after running it; the worlds after each view are under out/worlds/.
nlohmann::json trackPair(const std::string& name, const std::vector<std::filesystem::path>& frames,
                         const std::string& options) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / fmt::format("facet_pair_{}_{}", name, ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir / "seq");
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const std::string ext = frames[k].extension() == ".pcd" ? ".pcd" : ".depth.png";
    fs::copy_file(frames[k], dir / "seq" / fmt::format("frame-{:06}{}", k, ext));
    std::ofstream(dir / "seq" / fmt::format("frame-{:06}.pose.txt", k)) << "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
  }
  if (frames.front().extension() == ".png")
    fs::copy_file(frames.front().parent_path() / "intrinsics.txt", dir / "seq" / "intrinsics.txt");
  const std::string cmd = fmt::format("'{}' track '{}' --out '{}' {} > '{}' 2>&1", FACET_CLI, (dir / "seq").string(),
                                      (dir / "out").string(), options, (dir / "log.txt").string());
  const int rc = std::system(cmd.c_str());
  std::ifstream log(dir / "log.txt");
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_EQ(rc, 0) << text;
  fmt::print("{}", text);
  std::ifstream in(dir / "out" / "result.json");
  nlohmann::json j = nlohmann::json::parse(in);
  j["dir"] = dir.string();
  return j;
}

std::size_t deletedOtherThanMerged(const nlohmann::json& view) {
  std::size_t n = 0;
  for (const auto& d : view["deletions"]) n += d["rule"] != "merged" ? 1 : 0;
  return n;
}

// The tote, empty then full, and full then empty, each a two-view sequence (the SR300's sensor file,
// the camera from the folder's intrinsics.txt): objects only added remove nothing; objects taken out
// are deleted, and no face the empty tote is measured at is among them.
TEST(RealPairsThroughTrack, ToteAddedRemovesNothingAndTakenOutDeletesOnlyObjects) {
  SKIP_WITHOUT("tote_suction/empty.depth.png");
  const std::filesystem::path tote_dir = realDir() / "tote_suction";
  // The library's configuration (TrackerConfig{}, a file holding {}), as test_real's pairs run today:
  // facet track's recorded-sequence defaults widen δ by 4σ of the pose's uncertainty, and here the
  // registration pins the pose only to 10 mm / 1° (5 of 25 faces matched), so the low objects taken out
  // are not seen through beyond it and nothing is deleted (safe, but they stay: README, Real data).
  std::ofstream(std::filesystem::temp_directory_path() / "facet_library_config.json") << "{}";
  const std::string sr300 =
      fmt::format("--sensor '{}/calib/realsense_sr300.json' --depth-scale 0.0001 --config '{}'", FACET_SOURCE_DIR,
                  (std::filesystem::temp_directory_path() / "facet_library_config.json").string());
  const nlohmann::json added =
      trackPair("tote_added", {tote_dir / "empty.depth.png", tote_dir / "full.depth.png"}, sr300);
  ASSERT_EQ(added["views"].size(), 2u);
  EXPECT_EQ(deletedOtherThanMerged(added["views"][1]), 0u) << added["views"][1]["deletions"].dump();
  EXPECT_GT(added["views"][1]["added"].size(), 20u);

  const nlohmann::json taken =
      trackPair("tote_taken", {tote_dir / "full.depth.png", tote_dir / "empty.depth.png"}, sr300);
  ASSERT_EQ(taken["views"].size(), 2u);
  const nlohmann::json& v = taken["views"][1];
  ASSERT_FALSE(v.contains("refused")) << v.dump();
  // Who each deleted face was: the full world (after view 1) projected, judged on the raw depth images.
  const Tote& t = tote();
  const brep::BRep full_world =
      brep::load(std::filesystem::path(taken["dir"].get<std::string>()) / "out" / "worlds" / "frame-000000.world.json");
  const scene::Projection labels =
      projector().project(full_world, t.config.camera, Eigen::Isometry3d::Identity(), t.config.limits);
  std::size_t objects = 0, tote_faces = 0;
  for (const auto& d : v["deletions"]) {
    if (d["rule"] == "merged") continue;
    const brep::FaceId id = d["face"].get<brep::FaceId>();
    const Owner owner = ownerOf(t, labels.face_id, id);
    objects += owner == Owner::kObject ? 1 : 0;
    tote_faces += owner == Owner::kTote ? 1 : 0;
    // R itself holds only what the view looked through (as RealTote.TrackerKeepsTheToteAndDeletesOnlyObjects).
    const bool in_removed =
        std::find(v["removed"].begin(), v["removed"].end(), nlohmann::json(id)) != v["removed"].end();
    if (in_removed) {
      EXPECT_NE(owner, Owner::kTote) << "tote face " << id << " removed";
    }
  }
  // The known weakness that test guards at one face: without a working surface or hypotheses, D_H̄
  // walks from an object into a tote face the empty view did not measure.
  EXPECT_LE(tote_faces, 1u);
  fmt::print(
      "tote through facet track: empty -> full {} deleted; full -> empty {} deleted ({} objects', {} the tote's)\n",
      deletedOtherThanMerged(added["views"][1]), deletedOtherThanMerged(v), objects, tote_faces);
  EXPECT_GE(objects, 20u) << "the objects taken out must go";
  std::filesystem::remove_all(added["dir"].get<std::string>());
  std::filesystem::remove_all(taken["dir"].get<std::string>());
}

// The laptop frames 0 then 1 (a hand-held sensor moved slightly, nothing changed): PCD clouds, the
// camera estimated from the first, registration on: nothing deleted.
TEST(RealPairsThroughTrack, LaptopFramesDeleteNothing) {
  SKIP_WITHOUT("laptop_box_floor_1.pcd");
  const std::string sensor = fmt::format("--sensor '{}/calib/realsense_sr300.json'", FACET_SOURCE_DIR);  // limits only
  const nlohmann::json r =
      trackPair("laptop", {realDir() / "laptop_box_floor_0.pcd", realDir() / "laptop_box_floor_1.pcd"}, sensor);
  ASSERT_EQ(r["views"].size(), 2u);
  const nlohmann::json& v = r["views"][1];
  fmt::print("laptop 0 -> 1 through facet track: A {} V {} R {} O {}, {} deleted, registration {:.2f} mm {:.3f} deg\n",
             v["added"].size(), v["validated"].size(), v["removed"].size(), v["occluded"].size(),
             deletedOtherThanMerged(v), v["registration"]["translation_mm"].get<double>(),
             v["registration"]["rotation_deg"].get<double>());
  EXPECT_EQ(deletedOtherThanMerged(v), 0u) << v["deletions"].dump();
  EXPECT_TRUE(v["removed"].empty()) << v["removed"].dump();
  EXPECT_GE(v["validated"].size(), 8u);
  std::filesystem::remove_all(r["dir"].get<std::string>());
}

}  // namespace
}  // namespace facet
