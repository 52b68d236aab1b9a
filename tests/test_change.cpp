// Change detection: one test per rule, each failing when its rule is broken.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <nlohmann/json.hpp>
#include <random>
#include <type_traits>

#include "facet/change/change.hpp"
#include "facet/change/params_json.hpp"
#include "params_test_util.hpp"
#include "facet/core/error.hpp"
#include "facet/gpu/projector.hpp"
#include "projection_scenes.hpp"
#include "test_util.hpp"

namespace facet::brep {
struct BRepTestAccess {
  static std::vector<Face>& faces(BRep& b) { return b.faces_; }
};
}  // namespace facet::brep

namespace facet::change {
namespace {

using brep::BRep;
using brep::FaceId;
using brep::FaceInput;
using brep::shapes::TableObject;
using facet::testing::expectRoundTripped;
using facet::testing::lookAt;

gpu::Projector& projector() {
  static gpu::VulkanProjector p({.validation = true});
  return p;
}

TableObject box(double x, double y, double size, double height) {
  return {brep::Polygon2{brep::shapes::rectangle(size, size), {}}, height, x, y, 0.0, std::nullopt};
}

std::vector<FaceInput> table(std::vector<TableObject> objects) { return brep::shapes::tableScene(2.0, 1.6, objects); }

// A horizontal square floating at height z (something new held above the table).
FaceInput plate(double x0, double y0, double x1, double y1, double z) {
  FaceInput f;
  f.outer = {{x0, y0, z}, {x1, y0, z}, {x1, y1, z}, {x0, y1, z}};
  f.plane = brep::Plane{Eigen::Vector3d::UnitZ(), z};
  return f;
}

std::vector<FaceInput> operator+(std::vector<FaceInput> a, const std::vector<FaceInput>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// Face of `b` whose normal is closest to n among the non-table faces, and whose centroid is nearest c.
FaceId faceOf(const BRep& b, const Eigen::Vector3d& n, const Eigen::Vector3d& c = {0, 0, 0}) {
  FaceId best = brep::kNoFace;
  double best_score = 1e9;
  for (const auto& f : b.faces()) {
    if (f.working_surface || f.plane.normal.dot(n) < 0.99) continue;
    const double d = (f.centroid - c).norm();
    if (d < best_score) {
      best_score = d;
      best = f.id;
    }
  }
  return best;
}

bool has(const std::vector<FaceId>& v, FaceId id) { return std::find(v.begin(), v.end(), id) != v.end(); }

class ChangeTest : public ::testing::Test {
 public:
  sensor::SensorConfig config = sensor::nominalEnsensoN10();
  Eigen::Isometry3d above = lookAt({0, 0, 1.0}, {0, 0, 0});
  Eigen::Isometry3d oblique = lookAt({0, -0.6, 0.7}, {0, 0, 0});
  ChangeDetector detector;

  ChangeSet run(const BRep& world, const BRep& current, const Eigen::Isometry3d& T) {
    const auto [pw, pc] = projector().projectPair(world, current, config.camera, T, config.limits);
    return detector.classify(world, current, pw, pc);
  }
  void TearDown() override {
    const auto messages = projector().validationMessages();
    ASSERT_TRUE(messages.empty()) << messages.front();
  }
};

TEST_F(ChangeTest, NewBoxIsAdded) {
  const BRep world = BRep::build(table({}));
  const BRep current = BRep::build(table({box(0, 0, 0.1, 0.1)}));
  const ChangeSet c = run(world, current, oblique);
  EXPECT_TRUE(has(c.added, faceOf(current, Eigen::Vector3d::UnitZ())));
  EXPECT_TRUE(has(c.added, faceOf(current, -Eigen::Vector3d::UnitY())));
  EXPECT_TRUE(has(c.validated, world.faces().front().id));  // the table, now with a hole
  EXPECT_TRUE(c.removed.empty());
}

TEST_F(ChangeTest, SameBoxIsValidatedAlsoAsTwoPatches) {
  const BRep world = BRep::build(table({box(0, 0, 0.1, 0.1)}));
  const ChangeSet same = run(world, world, oblique);
  EXPECT_EQ(same.validated.size(), world.faces().size());
  EXPECT_TRUE(same.added.empty() && same.removed.empty());

  // The view reconstructs the top as two halves, and sees only the front wall.
  std::vector<FaceInput> faces = table({});
  faces[0].holes.push_back({{-0.05, -0.05, 0}, {-0.05, 0.05, 0}, {0.05, 0.05, 0}, {0.05, -0.05, 0}});
  faces.push_back(plate(-0.05, -0.05, 0.0, 0.05, 0.1));
  faces.push_back(plate(0.0, -0.05, 0.05, 0.05, 0.1));
  const BRep current = BRep::build(faces);
  const ChangeSet split = run(world, current, oblique);
  const FaceId top = faceOf(world, Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(has(split.validated, top));
  const auto it =
      std::find_if(split.partners.begin(), split.partners.end(), [&](const auto& p) { return p.first == top; });
  EXPECT_EQ(it->second.size(), 2u);
  EXPECT_TRUE(split.added.empty());
}

TEST_F(ChangeTest, BoxGoneWithTableSeenBehindIsRemoved) {
  const BRep world = BRep::build(table({box(0, 0, 0.1, 0.1)}));
  const BRep current = BRep::build(table({}));
  const ChangeSet c = run(world, current, oblique);
  const FaceId top = faceOf(world, Eigen::Vector3d::UnitZ());
  const FaceId front = faceOf(world, -Eigen::Vector3d::UnitY());
  EXPECT_TRUE(has(c.removed, top));
  EXPECT_TRUE(has(c.removed, front));
  const auto& e = c.world[static_cast<std::size_t>(world.findFace(top))];
  EXPECT_GT(e.behind, 100u);
  EXPECT_TRUE(e.visible);
  // Its back wall was never visible from here: occluded, not removed.
  EXPECT_TRUE(has(c.occluded, faceOf(world, Eigen::Vector3d::UnitY())));
}

// "Nothing measured" (what the update's companion rule reads) is the classifier's: a face the view
// looks at where the view shows nothing at all, not a face seen through or measured at its depth.
TEST_F(ChangeTest, NothingMeasuredIsAFaceLookedAtWhereTheViewShowsNothing) {
  const BRep world = BRep::build(table({}) + std::vector<FaceInput>{plate(-0.1, -0.1, 0.1, 0.1, 0.3)});
  const FaceId held = faceOf(world, Eigen::Vector3d::UnitZ());
  const auto evidence = [&](const ChangeSet& c) { return c.world[static_cast<std::size_t>(world.findFace(held))]; };
  // The plate is gone and the view shows nothing where it was (no table behind it in C either).
  std::vector<FaceInput> holed = table({});
  holed[0].holes.push_back({{-0.2, -0.2, 0}, {-0.2, 0.2, 0}, {0.2, 0.2, 0}, {0.2, -0.2, 0}});
  const WorldEvidence gone = evidence(run(world, BRep::build(holed), above));
  EXPECT_GE(gone.measurable, kNothingMeasuredPixelsMin);
  EXPECT_TRUE(gone.nothing_measured) << gone.missing << " of " << gone.measurable << " pixels show nothing";
  // Seen through to the table: removed, and not "nothing measured".
  const WorldEvidence through = evidence(run(world, BRep::build(table({})), above));
  EXPECT_TRUE(through.through);
  EXPECT_FALSE(through.nothing_measured);
  // Measured where it is.
  EXPECT_FALSE(evidence(run(world, world, above)).nothing_measured);
}

TEST_F(ChangeTest, HiddenByANewObjectIsOccluded) {
  const BRep world = BRep::build(table({box(0, 0, 0.1, 0.1)}));
  const BRep current = BRep::build(table({}) + std::vector<FaceInput>{plate(-0.15, -0.15, 0.15, 0.15, 0.4)});
  const ChangeSet c = run(world, current, above);
  const FaceId top = faceOf(world, Eigen::Vector3d::UnitZ());
  EXPECT_TRUE(has(c.occluded, top));
  EXPECT_GT(c.world[static_cast<std::size_t>(world.findFace(top))].front, 1000u);
  EXPECT_TRUE(has(c.added, current.faces().back().id));
}

TEST_F(ChangeTest, BackFacesHiddenByTheWorldItselfAreOccluded) {
  const BRep world = BRep::build(table({box(0, 0, 0.1, 0.1)}));
  // The view holds only what the camera could see: table, top, front wall.
  std::vector<FaceInput> faces;
  for (const auto& f : world.faceInputs()) {
    if (f.plane->normal.y() < 0.5) faces.push_back(f);
  }
  const BRep current = BRep::build(faces);
  const ChangeSet c = run(world, current, oblique);
  const FaceId back = faceOf(world, Eigen::Vector3d::UnitY());
  EXPECT_TRUE(has(c.occluded, back));
  EXPECT_EQ(c.world[static_cast<std::size_t>(world.findFace(back))].measurable, 0u);
  EXPECT_TRUE(c.removed.empty());
}

// A box that the view could not measure, and a view without it: the box must stay (occluded).
void expectKeptUnseen(ChangeTest& t, const BRep& world, const BRep& current, const Eigen::Isometry3d& T,
                      const sensor::SensorLimits& limits, FaceId face) {
  const auto [pw, pc] = projector().projectPair(world, current, t.config.camera, T, limits);
  const ChangeSet c = ChangeDetector().classify(world, current, pw, pc);
  EXPECT_TRUE(has(c.occluded, face)) << "face " << face
                                     << " should be occluded: " << c.toJson().dump(1).substr(0, 3000);
  EXPECT_FALSE(has(c.removed, face));
}

TEST_F(ChangeTest, OutsideTheFrustumIsOccluded) {
  const BRep world = BRep::build(table({box(0.9, 0, 0.1, 0.1)}));
  const BRep current = BRep::build(table({}));
  expectKeptUnseen(*this, world, current, above, config.limits, faceOf(world, Eigen::Vector3d::UnitZ()));
}

TEST_F(ChangeTest, BeyondTheRangeIsOccluded) {
  const BRep world = BRep::build(table({box(0, 0, 0.1, 0.1)}));
  const BRep current = BRep::build(table({}));
  const Eigen::Isometry3d far = lookAt({0, 0, 1.6}, {0, 0, 0});  // top at 1.5 m > 1.4 m
  const FaceId top = faceOf(world, Eigen::Vector3d::UnitZ());
  expectKeptUnseen(*this, world, current, far, config.limits, top);
  sensor::SensorLimits wide = config.limits;
  wide.range_max_m = 2.0;  // the rule matters: with a longer range the box is removed
  const auto [pw, pc] = projector().projectPair(world, current, config.camera, far, wide);
  EXPECT_TRUE(has(detector.classify(world, current, pw, pc).removed, top));
}

TEST_F(ChangeTest, GrazingWallIsOccluded) {
  // The box is gone; from almost straight above its front wall is seen ~77° from its normal, too
  // steep to measure, so the wall stays (occluded) while the top is removed.
  const BRep world = BRep::build(table({box(0, 0, 0.1, 0.1)}));
  const BRep current = BRep::build(table({}));
  const Eigen::Isometry3d steep = lookAt({0, -0.25, 0.95}, {0, 0, 0.05});
  const FaceId front = faceOf(world, -Eigen::Vector3d::UnitY());
  expectKeptUnseen(*this, world, current, steep, config.limits, front);
  sensor::SensorLimits lax = config.limits;
  lax.incidence_max_rad = 89.0 * std::numbers::pi / 180.0;
  const auto [pw, pc] = projector().projectPair(world, current, config.camera, steep, lax);
  EXPECT_TRUE(has(detector.classify(world, current, pw, pc).removed, front));
}

TEST_F(ChangeTest, StereoShadowIsOccluded) {
  // A tall box at the origin; a small box in its stereo shadow (x in [-0.15, -0.083] on the table).
  const BRep world = BRep::build(table({box(0, 0, 0.1, 0.4), box(-0.115, 0, 0.02, 0.02)}));
  const BRep current = BRep::build(table({box(0, 0, 0.1, 0.4)}));
  const FaceId small_top = faceOf(world, Eigen::Vector3d::UnitZ(), {-0.115, 0, 0.02});
  expectKeptUnseen(*this, world, current, above, config.limits, small_top);
  sensor::SensorLimits mono = config.limits;
  mono.stereo_check = false;
  const auto [pw, pc] = projector().projectPair(world, current, config.camera, above, mono);
  EXPECT_TRUE(has(detector.classify(world, current, pw, pc).removed, small_top));
}

TEST_F(ChangeTest, BelowTheMinimumSizeIsOccluded) {
  const BRep world = BRep::build(table({box(0.2, 0, 0.007, 0.03)}));
  const BRep current = BRep::build(table({}));
  const FaceId top = faceOf(world, Eigen::Vector3d::UnitZ());
  expectKeptUnseen(*this, world, current, above, config.limits, top);
}

TEST_F(ChangeTest, ReplacedObjectsOldFacesAreRemovedDespiteEqualShape) {
  // Box A taken away, box B of the same size put down 6 cm further: η pairs the tops (same normal,
  // same plane, 40 % overlap of the 10 cm tops is not enough, but the projective association is),
  // as in the paper's one error; the old top is seen through on 60 % of its pixels and removed.
  const BRep world = BRep::build(table({box(0, 0, 0.1, 0.1)}));
  const BRep current = BRep::build(table({box(0.06, 0, 0.1, 0.1)}));
  const ChangeSet c = run(world, current, above);
  const FaceId old_top = faceOf(world, Eigen::Vector3d::UnitZ());
  const FaceId new_top = faceOf(current, Eigen::Vector3d::UnitZ());
  const auto& e = c.world[static_cast<std::size_t>(world.findFace(old_top))];
  ASSERT_FALSE(e.partners.empty()) << "the shared pixels should have paired the tops";
  EXPECT_TRUE(e.through);
  EXPECT_TRUE(has(c.removed, old_top));
  EXPECT_TRUE(has(c.added, new_top));
  ChangeParams paper;
  paper.phi.seen_through_min = 2.0;  // no seen-through evidence: the pairing keeps the old top
  const auto [pw, pc] = projector().projectPair(world, current, config.camera, above, config.limits);
  const ChangeSet p = ChangeDetector(paper).classify(world, current, pw, pc);
  EXPECT_TRUE(has(p.validated, old_top));
}

TEST_F(ChangeTest, BoxShiftedByLessThanHalfItsSizeIsKept) {
  // 3 cm: the old top is seen through on only 30 % of its pixels and measured at its depth on the
  // rest. That is not enough evidence to delete it (a false removal deletes a real object); it is
  // validated and merged, and a later view that looks through more of it removes it.
  const BRep world = BRep::build(table({box(0, 0, 0.1, 0.1)}));
  const BRep current = BRep::build(table({box(0.03, 0, 0.1, 0.1)}));
  const ChangeSet c = run(world, current, above);
  const FaceId old_top = faceOf(world, Eigen::Vector3d::UnitZ());
  const auto& e = c.world[static_cast<std::size_t>(world.findFace(old_top))];
  EXPECT_GT(e.behind, 300u);
  EXPECT_TRUE(e.present);
  EXPECT_FALSE(e.through);
  EXPECT_TRUE(has(c.validated, old_top));
}

TEST_F(ChangeTest, SurfaceCutAtAnotherAngleIsValidatedByDepthAndNotAddedAgain) {
  // A noisy reconstruction fits the same plate 7° off (beyond η's 5°): no η or projective partner,
  // but the view measures the world's plate at its own depth, so it stays (validated by depth) and
  // the tilted patch is the same surface, not a new one (explained, not added).
  const double tilt = 7.0 * std::numbers::pi / 180.0;
  const BRep world = BRep::build(table({}) + std::vector<FaceInput>{plate(-0.05, -0.05, 0.05, 0.05, 0.3)});
  FaceInput tilted;
  for (const auto& [x, y] : {std::pair{-0.05, -0.05}, {0.05, -0.05}, {0.05, 0.05}, {-0.05, 0.05}}) {
    tilted.outer.emplace_back(x, y, 0.3 + y * std::tan(tilt));
  }
  tilted.plane = brep::Plane{Eigen::Vector3d(0, -std::sin(tilt), std::cos(tilt)), 0.3 * std::cos(tilt)};
  const BRep current = BRep::build(table({}) + std::vector<FaceInput>{tilted});
  const ChangeSet c = run(world, current, above);
  const FaceId top = faceOf(world, Eigen::Vector3d::UnitZ());
  const FaceId patch = current.faces().back().id;
  const auto& e = c.world[static_cast<std::size_t>(world.findFace(top))];
  EXPECT_TRUE(e.partners.empty()) << "7° is beyond η and the association's normal test";
  EXPECT_TRUE(e.present);
  EXPECT_TRUE(has(c.validated, top));
  EXPECT_TRUE(has(c.explained, patch));
  EXPECT_FALSE(has(c.added, patch));
}

// S: a world face that is one plane across two facets of a ridge (the reconstruction of an earlier
// view bridged them) is measured at its depth, but 2-5 mm off the measurement where the view's two
// facets fit it exactly. The facets are added and the plate superseded; with the plate itself measured,
// without a measurement, or with C covering only one facet, nothing is superseded and the facets are
// explained by the plate as before.
TEST_F(ChangeTest, APlaneAcrossTwoFacetsIsSupersededByTheFacetsThatFitTheMeasurement) {
  const double tilt = 11.0 * std::numbers::pi / 180.0, half = 0.05, ridge = 0.3;
  const double drop = half * std::tan(tilt);
  const BRep world = BRep::build(table({}) + std::vector<FaceInput>{plate(-0.05, -half, 0.05, half, ridge - drop / 2)});
  auto facet = [&](double sign) {  // from the ridge line y = 0 down to y = sign · half
    FaceInput f;
    f.outer = {
        {-0.05, 0.0, ridge}, {0.05, 0.0, ridge}, {0.05, sign * half, ridge - drop}, {-0.05, sign * half, ridge - drop}};
    if (sign < 0) std::reverse(f.outer.begin(), f.outer.end());
    return f;
  };
  const BRep current = BRep::build(table({}) + std::vector<FaceInput>{facet(1.0), facet(-1.0)});
  const BRep one_facet = BRep::build(table({}) + std::vector<FaceInput>{facet(1.0)});
  const FaceId top = faceOf(world, Eigen::Vector3d::UnitZ());
  const auto measure = [&](const BRep& truth) {
    return projector().project(truth, config.camera, above, config.limits).depth_m;
  };
  const auto [pw, pc] = projector().projectPair(world, current, config.camera, above, config.limits);
  const std::vector<FaceId> facets = {current.faces()[current.faces().size() - 2].id, current.faces().back().id};

  ChangeSet c;
  detector.classify(world, current, pw, pc, measure(current), c);
  const auto& e = c.world[static_cast<std::size_t>(world.findFace(top))];
  EXPECT_TRUE(e.partners.empty()) << "11° is beyond η";
  EXPECT_TRUE(e.present) << "measured within the depth tolerance";
  EXPECT_GT(e.fit_world_m, 4.0 * e.fit_current_m) << "the facets fit the measurement, the plate does not";
  EXPECT_TRUE(has(c.validated, top));
  EXPECT_TRUE(has(c.superseded, top));
  for (FaceId g : facets) EXPECT_TRUE(has(c.added, g)) << "facet " << g;
  EXPECT_TRUE(c.removed.empty());

  ChangeSet plate_measured;
  detector.classify(world, current, pw, pc, measure(world), plate_measured);
  EXPECT_TRUE(plate_measured.superseded.empty()) << "the plate fits its own measurement";
  EXPECT_TRUE(has(plate_measured.validated, top));
  for (FaceId g : facets) EXPECT_TRUE(has(plate_measured.explained, g)) << "facet " << g;

  EXPECT_TRUE(detector.classify(world, current, pw, pc).superseded.empty()) << "no measurement, no fit";

  const auto [pw1, pc1] = projector().projectPair(world, one_facet, config.camera, above, config.limits);
  ChangeSet half_covered;
  detector.classify(world, one_facet, pw1, pc1, measure(current), half_covered);
  EXPECT_TRUE(half_covered.superseded.empty()) << "A covers half the plate: its other half would be lost";
  EXPECT_TRUE(has(half_covered.validated, top));
  EXPECT_TRUE(has(half_covered.explained, one_facet.faces().back().id)) << "explained by the plate again";

  // A plate below the measured one, tilted 6° (beyond η) and 1 to 9 mm off: it fits worse, but lies
  // on one side of the measurement, as a face of a world built at a pose a few millimetres off does.
  const double tilt6 = 6.0 * std::numbers::pi / 180.0;
  FaceInput low;
  for (const auto& [x, y] : {std::pair{-0.04, -0.04}, {0.04, -0.04}, {0.04, 0.04}, {-0.04, 0.04}}) {
    low.outer.emplace_back(x, y, ridge - 0.001 - (0.04 - y) * std::tan(tilt6));
  }
  const BRep displaced = BRep::build(table({}) + std::vector<FaceInput>{low});
  const BRep flat = BRep::build(table({}) + std::vector<FaceInput>{plate(-0.04, -0.04, 0.04, 0.04, ridge)});
  const auto [pw2, pc2] = projector().projectPair(displaced, flat, config.camera, above, config.limits);
  ChangeSet one_side;
  detector.classify(displaced, flat, pw2, pc2, measure(flat), one_side);
  const auto& d = one_side.world[static_cast<std::size_t>(displaced.findFace(displaced.faces().back().id))];
  EXPECT_TRUE(d.partners.empty() && d.present);
  EXPECT_GT(d.fit_world_m, 4.0 * d.fit_current_m);
  EXPECT_GT(std::abs(d.fit_world_signed_m), 0.9 * d.fit_world_m) << "the measurement lies on one side";
  EXPECT_TRUE(one_side.superseded.empty()) << "displaced, not a poor plane";
}

TEST_F(ChangeTest, HalfSeenThroughHalfHiddenIsRemoved) {
  const BRep world = BRep::build(table({box(0, 0, 0.1, 0.1)}));
  const BRep current = BRep::build(table({}) + std::vector<FaceInput>{plate(-0.2, -0.2, 0.0, 0.2, 0.4)});
  const ChangeSet c = run(world, current, above);
  const FaceId top = faceOf(world, Eigen::Vector3d::UnitZ());
  const auto& e = c.world[static_cast<std::size_t>(world.findFace(top))];
  EXPECT_GT(e.front, 500u);
  EXPECT_GT(e.behind, 500u);
  EXPECT_TRUE(has(c.removed, top));
}

TEST_F(ChangeTest, StaticSceneFromTwentyPosesRemovesNothing) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  const BRep world = facet::testing::randomScene(7, 12);
  Eigen::Isometry3d jitter = Eigen::Isometry3d::Identity();
  jitter.linear() = Eigen::AngleAxisd(0.001, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  jitter.translation() = Eigen::Vector3d(0.001, -0.001, 0.0005);
  const BRep current = world.transformed(jitter);  // a reconstruction with 1 mm / 0.06° error
  for (int i = 0; i < 20; ++i) {
    const double a = std::numbers::pi * (i / 10.0);
    const Eigen::Vector3d eye(0.6 * std::cos(a) + 0.05 * u(rng), 0.6 * std::sin(a) + 0.05 * u(rng),
                              0.55 + 0.2 * u(rng));
    const ChangeSet c = run(world, current, lookAt(eye, {0.05 * u(rng), 0.05 * u(rng), 0}));
    EXPECT_TRUE(c.removed.empty()) << "pose " << i << ": " << c.removed.size() << " faces removed, first "
                                   << c.removed.front() << c.toJson().dump(1);
    EXPECT_TRUE(c.added.empty()) << "pose " << i;
  }
}

// With the view's measured depth, a surface measured at a world face's depth is evidence that the face
// is there, even where the reconstruction left a gap in C; the measurement never removes a face (what
// lies behind must be a reconstructed surface of C). The measurement is the true scene rendered here.
TEST_F(ChangeTest, MeasuredDepthValidatesWhereTheReconstructionLeftAGapAndNeverRemoves) {
  const BRep world = BRep::build(table({box(0, 0, 0.1, 0.1)}));
  // C: the table with a gap around the box's place (the reconstruction made no face there).
  std::vector<FaceInput> gap = table({});
  gap[0].holes.push_back({{-0.12, -0.12, 0}, {-0.12, 0.12, 0}, {0.12, 0.12, 0}, {0.12, -0.12, 0}});
  const BRep current = BRep::build(gap);
  const FaceId top = faceOf(world, Eigen::Vector3d::UnitZ());
  const auto measure = [&](const BRep& truth) {
    return projector().project(truth, config.camera, oblique, config.limits).depth_m;
  };
  const auto [pw, pc] = projector().projectPair(world, current, config.camera, oblique, config.limits);

  const ChangeSet by_c = detector.classify(world, current, pw, pc);
  EXPECT_TRUE(has(by_c.occluded, top)) << "C alone shows nothing there: no evidence either way";

  // The box gone, the table measured behind it, but C has no surface there: still no decision.
  ChangeSet gone;
  detector.classify(world, current, pw, pc, measure(BRep::build(table({}))), gone);
  EXPECT_TRUE(gone.removed.empty());
  EXPECT_TRUE(has(gone.occluded, top));

  ChangeSet there;
  detector.classify(world, current, pw, pc, measure(world), there);
  EXPECT_TRUE(has(there.validated, top)) << "the box measured where it was";
  EXPECT_TRUE(there.world[static_cast<std::size_t>(world.findFace(top))].present);
  EXPECT_TRUE(there.removed.empty());

  // Where C (wrongly) shows the table behind the top but the sensor measured the top where it is, the
  // measurement wins: kept.
  const BRep without = BRep::build(table({}));
  const auto [pw2, pc2] = projector().projectPair(world, without, config.camera, oblique, config.limits);
  ASSERT_TRUE(has(detector.classify(world, without, pw2, pc2).removed, top));
  ChangeSet contradicted;
  detector.classify(world, without, pw2, pc2, measure(world), contradicted);
  EXPECT_TRUE(has(contradicted.validated, top));
  EXPECT_TRUE(contradicted.removed.empty());

  // No measurement at all (every pixel NaN) is no evidence: as C alone, nothing removed.
  ChangeSet blind;
  detector.classify(world, current, pw, pc, std::vector<float>(pw.depth_m.size(), std::nanf("")), blind);
  EXPECT_TRUE(blind.removed.empty());
  EXPECT_TRUE(has(blind.occluded, top));

  ChangeSet bad;
  EXPECT_THROW(detector.classify(world, current, pw, pc, std::vector<float>(10, 1.0f), bad), Error);
  EXPECT_TRUE(bad.removed.empty() && bad.validated.empty() && bad.world.empty());
  // A kept ChangeSet that held a view's result is left cleared by the refusal, not half written.
  EXPECT_THROW(detector.classify(world, current, pw, pc, std::vector<float>(10, 1.0f), there), Error);
  EXPECT_TRUE(there.validated.empty() && there.occluded.empty() && there.added.empty() && there.partners.empty());
}

// A surface just behind a world face (within through_margin · δ) is no evidence that the face is
// gone: a curved object's facet or a face built at a pose a few millimetres off sees its surface
// there. A top that is gone shows what lay behind it, further away.
TEST_F(ChangeTest, JustBehindIsNotSeenThroughButFarBehindIs) {
  const BRep world = BRep::build(table({box(0, 0, 0.1, 0.1)}));
  const FaceId top = faceOf(world, Eigen::Vector3d::UnitZ());
  const double z = (above.translation() - Eigen::Vector3d(0, 0, 0.1)).norm();  // the top's depth from above
  const double delta = detector.params().phi.depth_tol_m + detector.params().phi.depth_tol_per_m2 * z * z;
  const double margin = detector.params().phi.through_margin;
  // The top measured 1.2 δ lower: beyond the depth tolerance, within the margin.
  const ChangeSet near = run(world, BRep::build(table({box(0, 0, 0.1, 0.1 - 1.2 * delta)})), above);
  const WorldEvidence& e = near.world[static_cast<std::size_t>(world.findFace(top))];
  EXPECT_GT(e.near_behind, 100u);
  EXPECT_EQ(e.behind, 0u);
  EXPECT_FALSE(has(near.removed, top));
  // Lower by more than the margin: seen through.
  const ChangeSet far = run(world, BRep::build(table({box(0, 0, 0.1, 0.1 - 1.2 * margin * delta)})), above);
  EXPECT_TRUE(has(far.removed, top));
  EXPECT_GT(far.world[static_cast<std::size_t>(world.findFace(top))].behind, 100u);
}

TEST_F(ChangeTest, EmptyModels) {
  const BRep scene = BRep::build(table({box(0, 0, 0.1, 0.1)}));
  const ChangeSet from_nothing = run(BRep{}, scene, oblique);
  EXPECT_EQ(from_nothing.added.size(), scene.faces().size());
  const ChangeSet nothing_seen = run(scene, BRep{}, oblique);
  EXPECT_EQ(nothing_seen.occluded.size(), scene.faces().size());  // no evidence of absence
  EXPECT_TRUE(nothing_seen.removed.empty());
}

TEST_F(ChangeTest, BadInput) {
  const BRep scene = BRep::build(table({box(0, 0, 0.1, 0.1)}));
  const auto [pw, pc] = projector().projectPair(scene, scene, config.camera, oblique, config.limits);
  sensor::StereoCamera small = config.camera;
  small.left.width = 320;
  small.left.height = 240;
  const scene::Projection other = projector().project(scene, small, oblique, config.limits);
  EXPECT_THROW((void)detector.classify(scene, scene, pw, other), Error);
  const BRep unrelated = BRep::build(table({box(0, 0, 0.1, 0.1), box(0.3, 0, 0.1, 0.1)}));
  EXPECT_THROW((void)detector.classify(scene, unrelated, pw, pc), Error);
  BRep nan = scene;
  brep::BRepTestAccess::faces(nan)[1].plane.normal.x() = std::nan("");
  try {
    (void)detector.classify(scene, nan, pw, pc);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("NaN or infinite plane"), std::string::npos) << e.what();
  }
  Eigen::Isometry3d sheared = oblique;
  sheared.linear()(0, 1) += 0.3;
  EXPECT_THROW((void)projector().projectPair(scene, scene, config.camera, sheared, config.limits), Error);
}

TEST(ChangeJson, SetsAndEvidenceAreWritten) {
  ChangeSet c;
  c.added = {4};
  c.removed = {2};
  c.world.push_back({2, 10, 8, 0, 8, 0, 0, true, {}});
  const auto j = c.toJson();
  EXPECT_EQ(j["added"][0], 4);
  EXPECT_EQ(j["removed"][0], 2);
  EXPECT_EQ(j["evidence"]["world"]["2"]["behind"], 8);
  EXPECT_TRUE(j.contains("params"));
}

using facet::testing::leaves;

TEST(ChangeParamsJson, EveryFieldRoundTrips) {
  const ChangeParams fresh;
  ChangeParams set;
  set.eta.normal_angle_max_rad = 0.1;
  set.eta.plane_distance_max_m = 0.02;
  set.eta.overlap_min = 0.6;
  set.phi.depth_tol_m = 0.006;
  set.phi.depth_tol_per_m2 = 0.007;
  set.phi.seen_pixels_min = 12;
  set.phi.seen_fraction_min = 0.25;
  set.phi.seen_through_min = 0.55;
  set.phi.present_fraction_min = 0.35;
  set.phi.explained_fraction_min = 0.45;
  set.phi.through_margin = 2.0;
  set.phi.supersede_fit_ratio = 3.0;
  set.phi.supersede_fit_margin_m = 0.001;
  set.phi.supersede_cover_min = 0.7;
  set.phi.pose_sigma_k = 2.5;
  const std::string text = paramsToJson(set).dump(2);
  const ChangeParams back = paramsFromJson(nlohmann::json::parse(text), "change parameters");
  std::size_t checked = 0;
  FACET_EXPECT_ROUND_TRIP(eta.normal_angle_max_rad);
  FACET_EXPECT_ROUND_TRIP(eta.plane_distance_max_m);
  FACET_EXPECT_ROUND_TRIP(eta.overlap_min);
  FACET_EXPECT_ROUND_TRIP(phi.depth_tol_m);
  FACET_EXPECT_ROUND_TRIP(phi.depth_tol_per_m2);
  FACET_EXPECT_ROUND_TRIP(phi.seen_pixels_min);
  FACET_EXPECT_ROUND_TRIP(phi.seen_fraction_min);
  FACET_EXPECT_ROUND_TRIP(phi.seen_through_min);
  FACET_EXPECT_ROUND_TRIP(phi.present_fraction_min);
  FACET_EXPECT_ROUND_TRIP(phi.explained_fraction_min);
  FACET_EXPECT_ROUND_TRIP(phi.through_margin);
  FACET_EXPECT_ROUND_TRIP(phi.supersede_fit_ratio);
  FACET_EXPECT_ROUND_TRIP(phi.supersede_fit_margin_m);
  FACET_EXPECT_ROUND_TRIP(phi.supersede_cover_min);
  FACET_EXPECT_ROUND_TRIP(phi.pose_sigma_k);
#undef FACET_EXPECT_ROUND_TRIP
  EXPECT_EQ(checked, leaves(nlohmann::json::parse(text))) << "the writer writes a field this test does not check";
}

TEST(ChangeParamsJson, UnknownKeysAndBadValuesAreNamed) {
  auto refusal = [](const std::string& text) {
    try {
      (void)paramsFromJson(nlohmann::json::parse(text), "change parameters");
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidFile) << e.what();
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(refusal(R"({"phi": {"seen_pixel_min": 3}})").find("unknown key 'seen_pixel_min'"), std::string::npos);
  EXPECT_NE(refusal(R"({"theta": {}})").find("unknown key 'theta'"), std::string::npos);
  EXPECT_NE(refusal(R"({"phi": {"seen_pixels_min": 1.5}})").find("phi.seen_pixels_min"), std::string::npos);
  EXPECT_NE(refusal(R"({"eta": {"overlap_min": 1.5}})").find("eta.overlap_min must be a fraction"), std::string::npos);
  EXPECT_NE(refusal(R"({"eta": 5})").find("expected an object"), std::string::npos);
  EXPECT_NE(
      refusal(R"({"phi": {"through_margin": 0.5}})").find("phi.through_margin must be a finite factor of at least 1"),
      std::string::npos);
  EXPECT_NE(refusal(R"({"phi": {"supersede_fit_ratio": 0.9}})")
                .find("phi.supersede_fit_ratio must be a finite factor of at least 1"),
            std::string::npos);
  EXPECT_NE(refusal(R"({"phi": {"supersede_cover_min": 1.2}})").find("phi.supersede_cover_min must be a fraction"),
            std::string::npos);
  EXPECT_EQ(paramsFromJson(nlohmann::json::object(), "change parameters").phi.seen_pixels_min,
            ChangeParams{}.phi.seen_pixels_min);
}

}  // namespace
}  // namespace facet::change
