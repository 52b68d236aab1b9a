// The Vulkan projector against the CPU reference, exact expectations on simple scenes, each sensor
// limit, bad input, buffer reuse, and a silent validation layer.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "facet/core/error.hpp"
#include "facet/gpu/projector.hpp"
#include "gpu/mesh.hpp"
#include "projection_scenes.hpp"

namespace facet::gpu {
namespace {

using brep::BRep;
using facet::testing::lookAt;
using namespace facet::scene;  // Projection and its pixel flags

// Under the sanitizers (the CPU reference runs 5-10x slower) the sweeps against the reference take
// fewer scenes; the release build runs them whole.
#ifdef FACET_SANITIZED
constexpr std::uint32_t kRandomScenes = 3;
constexpr bool kLargeReference = false;
#else
constexpr std::uint32_t kRandomScenes = 8;
constexpr bool kLargeReference = true;
#endif

// One projector with the validation layer for the whole binary; every test checks it stayed silent.
Projector& projector() {
  static VulkanProjector p({.validation = true});
  return p;
}

class ProjectorTest : public ::testing::Test {
 protected:
  sensor::SensorConfig config = sensor::nominalEnsensoN10();
  void TearDown() override {
    const auto messages = projector().validationMessages();
    ASSERT_TRUE(messages.empty()) << "Vulkan validation: " << messages.front();
  }
  std::size_t countFlag(const Projection& p, brep::FaceId face, std::uint8_t flag) const {
    std::size_t n = 0;
    for (std::size_t k = 0; k < p.face_id.size(); ++k) n += (p.face_id[k] == face && (p.flags[k] & flag)) ? 1 : 0;
    return n;
  }
  std::size_t countFace(const Projection& p, brep::FaceId face) const {
    return static_cast<std::size_t>(std::count(p.face_id.begin(), p.face_id.end(), face));
  }
};

BRep boxOnTable(double size, double height, double x = 0.0, double y = 0.0) {
  return BRep::build(brep::shapes::tableScene(
      2.0, 1.6, {{brep::Polygon2{brep::shapes::rectangle(size, size), {}}, height, x, y, 0.0, std::nullopt}}));
}

// The GPU projection against the CPU reference of the same scene (bounds: AgreementBounds); the
// message carries the measured worst cases.
void expectAgreement(const Projection& gpu, const Projection& cpu, const std::string& what) {
  const facet::testing::ProjectionAgreement agreement = facet::testing::compareProjections(gpu, cpu);
  EXPECT_TRUE(agreement.violations.empty()) << what << ": " << agreement.violations << "\n" << agreement.summary();
}

brep::FaceId topFace(const BRep& b) {
  for (const auto& f : b.faces()) {
    if (!f.working_surface && f.plane.normal.z() > 0.99) return f.id;
  }
  return brep::kNoFace;
}

TEST_F(ProjectorTest, RunsOnADevice) { EXPECT_FALSE(projector().deviceName().empty()); }

TEST_F(ProjectorTest, BoxSeenHeadOnHasExactIdsAndDepths) {
  const BRep scene = boxOnTable(0.2, 0.1);
  const Eigen::Isometry3d T = lookAt({0, 0, 1.0}, {0, 0, 0});
  const Projection p = projector().project(scene, config.camera, T, config.limits);
  const auto& cam = config.camera.left;
  const int ci = static_cast<int>(cam.cx), cj = static_cast<int>(cam.cy);
  const brep::FaceId top = topFace(scene);
  const brep::FaceId table = scene.faces().front().id;
  // The top (0.1 m half-width at 0.9 m) ends fx * 0.1 / 0.9 = 66.7 px from the centre.
  EXPECT_EQ(p.face_id[p.index(ci, cj)], top);
  EXPECT_NEAR(p.depth_m[p.index(ci, cj)], 0.9f, 1e-5f);
  EXPECT_EQ(p.face_id[p.index(ci + 62, cj)], top);
  EXPECT_EQ(p.face_id[p.index(ci, cj - 62)], top);
  EXPECT_EQ(p.face_id[p.index(ci + 68, cj)], table);
  EXPECT_NEAR(p.depth_m[p.index(ci + 68, cj)], 1.0f, 1e-5f);
  EXPECT_EQ(p.face_id[p.index(0, 0)], table);  // the 2 m × 1.6 m table fills the view (±0.63 m × ±0.40 m at 1 m)
  EXPECT_TRUE(p.measurable(p.index(ci, cj)));
  // Walls are seen edge-on from straight above: none of their pixels may be measurable.
  for (const auto& f : scene.faces()) {
    if (std::abs(f.plane.normal.z()) < 1e-9) {
      EXPECT_EQ(countFlag(p, f.id, kMeasurable), 0u);
    }
  }
  const auto& ref = projectReference(scene, config.camera, T, config.limits);
  EXPECT_EQ(ref.face_id[ref.index(ci, cj)], top);
  EXPECT_NEAR(ref.depth_m[ref.index(ci, cj)], 0.9f, 1e-5f);
  expectAgreement(p, ref, "box head-on");
}

TEST_F(ProjectorTest, AgreesWithCpuReferenceOnRandomScenes) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (std::uint32_t seed = 0; seed < kRandomScenes; ++seed) {
    const BRep scene = facet::testing::randomScene(seed, 4 + static_cast<int>(seed) * 2);
    const Eigen::Vector3d eye(0.5 * u(rng), -0.6 + 0.2 * u(rng), 0.6 + 0.3 * u(rng));
    const Eigen::Isometry3d T = lookAt(eye, {0.1 * u(rng), 0.1 * u(rng), 0});
    const Projection gpu = projector().project(scene, config.camera, T, config.limits);
    const Projection cpu = projectReference(scene, config.camera, T, config.limits);
    std::size_t on_face = 0, depth_off = 0;
    for (std::size_t k = 0; k < gpu.face_id.size(); ++k) {
      if (gpu.face_id[k] == cpu.face_id[k] && gpu.face_id[k] != brep::kNoFace) {
        // Where a face is seen almost edge-on, a pixel's depth changes fast across the pixel: a few such
        // pixels may differ by more than 1e-4 (seen with the clang build's CPU reference), none by 0.2 %.
        ++on_face;
        depth_off += std::abs(gpu.depth_m[k] - cpu.depth_m[k]) > 1e-4f * cpu.depth_m[k] ? 1 : 0;
        ASSERT_NEAR(gpu.depth_m[k], cpu.depth_m[k], 2e-3f * cpu.depth_m[k]);
      }
    }
    EXPECT_LE(static_cast<double>(depth_off), 1e-3 * static_cast<double>(on_face)) << "seed " << seed;
    expectAgreement(gpu, cpu, "seed " + std::to_string(seed));
  }
}

// Faces outside both cameras' views are not drawn; every face inside still is (the CPU reference
// draws all of them).
TEST_F(ProjectorTest, CullsFacesOutsideTheViewAndKeepsEveryFaceInside) {
  const BRep world = facet::testing::boxGridScene(2000);
  const BRep current = facet::testing::boxGridScene(2000, 0.002);
  const std::size_t triangles =
      gpu::internal::buildMesh(world).indices.size() / 3 + gpu::internal::buildMesh(current).indices.size() / 3;
  for (const auto& [eye, target] : {std::pair<Eigen::Vector3d, Eigen::Vector3d>{{0.3, 0.1, 0.3}, {0.35, 0.3, 0.0}},
                                    {{-0.4, -0.5, 0.25}, {-0.3, -0.3, 0.0}},
                                    {{0.0, -0.55, 0.75}, {0.0, 0.0, 0.0}}}) {
    const Eigen::Isometry3d T = lookAt(eye, target);
    const auto [pw, pc] = projector().projectPair(world, current, config.camera, T, config.limits);
    const std::uint64_t drawn = projector().stats().triangles_drawn;
    EXPECT_LE(drawn, triangles);
    expectAgreement(pw, projectReference(world, config.camera, T, config.limits), "world, culled view");
    expectAgreement(pc, projectReference(current, config.camera, T, config.limits), "current, culled view");
    std::printf("from (%.2f, %.2f, %.2f): %llu of %zu triangles drawn\n", eye.x(), eye.y(), eye.z(),
                static_cast<unsigned long long>(drawn), triangles);
    // The close-ups see a part of the table (the table face itself, 2,400 triangles per model with
    // its 400 holes, is always drawn, and a few culled faces between drawn ones are drawn too, to
    // keep the number of draws small). Measured: 7,624 and 9,232 of 12,772; the whole view all.
    if (eye.z() < 0.5) {
      EXPECT_LT(drawn, triangles * 3 / 4) << "close-up from " << eye.transpose();
    }
  }
}

TEST_F(ProjectorTest, ProjectPairEqualsTwoProjections) {
  const BRep world = facet::testing::randomScene(1, 8);
  const BRep current = boxOnTable(0.15, 0.2, 0.1, 0.05);
  const Eigen::Isometry3d T = lookAt({0.2, -0.5, 0.7}, {0, 0, 0});
  const auto [pw, pc] = projector().projectPair(world, current, config.camera, T, config.limits);
  const Projection w = projector().project(world, config.camera, T, config.limits);
  const Projection c = projector().project(current, config.camera, T, config.limits);
  EXPECT_EQ(pw.face_id, w.face_id);
  EXPECT_EQ(pw.flags, w.flags);
  EXPECT_EQ(pw.depth_m, w.depth_m);
  EXPECT_EQ(pc.face_id, c.face_id);
  EXPECT_EQ(pc.flags, c.flags);
  EXPECT_EQ(pc.face_pixels, c.face_pixels);
  EXPECT_EQ(pc.depth_m, c.depth_m);
}

TEST_F(ProjectorTest, FrustumKeepsOutFacesOutsideTheView) {
  const Eigen::Isometry3d T = lookAt({0, 0, 1.0}, {0, 0, 0});
  const BRep inside = boxOnTable(0.1, 0.1, 0.0, 0.0);
  const BRep outside = boxOnTable(0.1, 0.1, 0.8, 0.0);  // beyond the 0.56 m half-width seen at 0.9 m
  for (const auto& [scene, expect_seen] : {std::pair{&inside, true}, std::pair{&outside, false}}) {
    const Projection p = projector().project(*scene, config.camera, T, config.limits);
    EXPECT_EQ(countFace(p, topFace(*scene)) > 0, expect_seen);
  }
}

TEST_F(ProjectorTest, RangeLimit) {
  const BRep scene = boxOnTable(0.1, 0.1);
  const Eigen::Isometry3d T = lookAt({0, 0, 2.0}, {0, 0, 0});
  const brep::FaceId table = scene.faces().front().id;
  const Projection far = projector().project(scene, config.camera, T, config.limits);
  EXPECT_GT(countFace(far, table), 1000u);
  EXPECT_EQ(countFlag(far, table, kMeasurable), 0u);
  EXPECT_EQ(countFlag(far, table, kOutOfRange), countFace(far, table));
  sensor::SensorLimits wide = config.limits;
  wide.range_max_m = 3.0;
  const Projection ok = projector().project(scene, config.camera, T, wide);
  EXPECT_GT(countFlag(ok, table, kMeasurable), 1000u);
}

TEST_F(ProjectorTest, IncidenceLimit) {
  const BRep scene = boxOnTable(0.1, 0.1, 0.7, 0.6);  // off the line of sight
  const brep::FaceId table = scene.faces().front().id;
  // Looking at the table centre from 70° and from 30° off its normal, 1 m away.
  auto at = [&](double deg) {
    const double a = deg * std::numbers::pi / 180.0;
    return lookAt({0, -std::sin(a), std::cos(a)}, {0, 0, 0});
  };
  const Projection steep = projector().project(scene, config.camera, at(30), config.limits);
  const Projection grazing = projector().project(scene, config.camera, at(75), config.limits);
  const std::size_t ci = steep.index(static_cast<int>(config.camera.left.cx), static_cast<int>(config.camera.left.cy));
  EXPECT_EQ(steep.face_id[ci], table);
  EXPECT_TRUE(steep.measurable(ci));
  EXPECT_EQ(grazing.face_id[ci], table);
  EXPECT_TRUE(grazing.flags[ci] & kGrazing);
  sensor::SensorLimits lax = config.limits;
  lax.incidence_max_rad = 85.0 * std::numbers::pi / 180.0;
  EXPECT_TRUE(projector().project(scene, config.camera, at(75), lax).measurable(ci));
}

TEST_F(ProjectorTest, StereoShadowBehindABox) {
  // A tall box seen from above: the right camera (+x) cannot see the table just left (-x) of it.
  const BRep scene = boxOnTable(0.1, 0.3);
  const Eigen::Isometry3d T = lookAt({0, 0, 1.0}, {0, 0, 0});
  const brep::FaceId table = scene.faces().front().id;
  const Projection p = projector().project(scene, config.camera, T, config.limits);
  const std::size_t shadow = countFlag(p, table, kStereoShadow);
  EXPECT_GT(shadow, 500u);
  // Shadowed table pixels lie on the -x (left) side of the box.
  const auto& cam = config.camera.left;
  for (int j = 0; j < cam.height; ++j) {
    for (int i = 0; i < cam.width; ++i) {
      const std::size_t k = p.index(i, j);
      if (p.face_id[k] == table && (p.flags[k] & kStereoShadow)) {
        ASSERT_LT(i, static_cast<int>(cam.cx)) << "shadow at (" << i << ", " << j << ")";
      }
    }
  }
  sensor::SensorLimits mono = config.limits;
  mono.stereo_check = false;
  EXPECT_EQ(countFlag(projector().project(scene, config.camera, T, mono), table, kStereoShadow), 0u);
  const Projection cpu = projectReference(scene, config.camera, T, config.limits);
  expectAgreement(p, cpu, "tall box");  // the table's stereo-shadow count among the rest
}

TEST_F(ProjectorTest, MinimumSizeRule) {
  const BRep scene = boxOnTable(0.007, 0.007);  // a 7 mm cube: about 4 × 4 pixels of top at 1 m
  const Eigen::Isometry3d T = lookAt({0, 0, 1.0}, {0, 0, 0});
  const brep::FaceId top = topFace(scene);
  const Projection p = projector().project(scene, config.camera, T, config.limits);
  EXPECT_GT(countFace(p, top), 0u);
  EXPECT_LT(countFace(p, top), static_cast<std::size_t>(config.limits.min_face_pixels));
  EXPECT_EQ(countFlag(p, top, kMeasurable), 0u);
  EXPECT_EQ(countFlag(p, top, kTooSmall), countFace(p, top));
  sensor::SensorLimits any = config.limits;
  any.min_face_pixels = 0;
  EXPECT_EQ(countFlag(projector().project(scene, config.camera, T, any), top, kMeasurable), countFace(p, top));
}

TEST_F(ProjectorTest, EmptyBRepGivesNoFaceAnywhere) {
  const Projection p = projector().project(BRep{}, config.camera, lookAt({0, 0, 1}, {0, 0, 0}), config.limits);
  EXPECT_TRUE(std::all_of(p.face_id.begin(), p.face_id.end(), [](brep::FaceId f) { return f == brep::kNoFace; }));
  EXPECT_TRUE(std::all_of(p.depth_m.begin(), p.depth_m.end(), [](float d) { return std::isinf(d); }));
}

TEST_F(ProjectorTest, RefusesBadCameraAndPose) {
  const BRep scene = boxOnTable(0.1, 0.1);
  const Eigen::Isometry3d T = lookAt({0, 0, 1}, {0, 0, 0});
  sensor::StereoCamera bad = config.camera;
  bad.left.fx = 0;
  EXPECT_THROW((void)projector().project(scene, bad, T, config.limits), Error);
  bad = config.camera;
  bad.left.width = -5;
  EXPECT_THROW((void)projector().project(scene, bad, T, config.limits), Error);
  Eigen::Isometry3d scaled = T;
  scaled.linear() *= 1.5;
  try {
    (void)projector().project(scene, config.camera, scaled, config.limits);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("T_world_cam is not a rigid transform"), std::string::npos);
  }
  EXPECT_THROW((void)projectReference(scene, bad, T, config.limits), Error);
}

// A camera of the planner's size (a quarter of the N10's 752 x 480, rounded).
sensor::StereoCamera smallCamera(const sensor::StereoCamera& full) { return full.scaled(188.0 / full.left.width); }

// Views around a scene at varying distances, so that the stereo check, the range and the
// incidence limits all cut something in some of them.
std::vector<Eigen::Isometry3d> viewsAround(int count, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Isometry3d> poses;
  for (int k = 0; k < count; ++k) {
    const Eigen::Vector3d eye(0.6 * u(rng), -0.5 + 0.3 * u(rng), 0.5 + 0.4 * u(rng));
    poses.push_back(lookAt(eye, {0.15 * u(rng), 0.15 * u(rng), 0}));
  }
  return poses;
}

TEST_F(ProjectorTest, ProjectManyEqualsOneProjectionPerPose) {
  const BRep scene = facet::testing::randomScene(3, 10);
  const sensor::StereoCamera camera = smallCamera(config.camera);
  const std::vector<Eigen::Isometry3d> poses = viewsAround(23, 5);  // 3 rows of the atlas, the last one short
  std::vector<Projection> many;
  projector().projectMany(scene, camera, poses, config.limits, many);
  ASSERT_EQ(many.size(), poses.size());
  std::size_t measurable = 0;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const Projection one = projector().project(scene, camera, poses[k], config.limits);
    ASSERT_EQ(many[k].width, camera.left.width);
    // The same rasteriser at another place of the framebuffer: the edge and depth interpolation of
    // a tile offset by x0 rounds differently in the last float bits, so a pixel on a face's border may
    // change face, and depths agree to float precision, not bit for bit.
    std::size_t face_off = 0, flag_off = 0;
    float depth_off = 0.0f;
    for (std::size_t i = 0; i < one.face_id.size(); ++i) {
      face_off += many[k].face_id[i] != one.face_id[i] ? 1 : 0;
      flag_off += many[k].flags[i] != one.flags[i] ? 1 : 0;
      if (many[k].face_id[i] == one.face_id[i] && one.face_id[i] != brep::kNoFace) {
        depth_off = std::max(depth_off, std::abs(many[k].depth_m[i] - one.depth_m[i]) / one.depth_m[i]);
      }
    }
    // Measured: no face, at most 2 flags (of 22,560 pixels), depth 6e-5 of the depth.
    const std::size_t pixels = one.face_id.size();
    EXPECT_LE(face_off, pixels / 1000) << "pose " << k;
    EXPECT_LE(flag_off, pixels / 1000) << "pose " << k;
    EXPECT_LE(depth_off, 2e-4f) << "pose " << k;
    if (k == 0) {  // the view at the atlas' origin is drawn exactly as alone
      EXPECT_EQ(many[k].face_id, one.face_id);
      EXPECT_EQ(many[k].depth_m, one.depth_m);
    }
    expectAgreement(many[k], projectReference(scene, camera, poses[k], config.limits), "pose " + std::to_string(k));
    for (auto c : one.face_pixels) measurable += c;
  }
  EXPECT_GT(measurable, 23u * 2000u);  // the views see the scene
  // The CPU reference's projectMany is the same call per pose.
  CpuProjector cpu;
  std::vector<Projection> reference;
  cpu.projectMany(scene, camera, poses, config.limits, reference);
  EXPECT_EQ(reference[7].face_id, projectReference(scene, camera, poses[7], config.limits).face_id);
}

TEST_F(ProjectorTest, ProjectManySplitsBatchesBeyondTheAtlasAndReusesIt) {
  const BRep scene = facet::testing::randomScene(4, 6);
  const sensor::StereoCamera camera = config.camera;  // 752 x 480: 5 x 8 views per 4096² atlas
  const std::vector<Eigen::Isometry3d> poses = viewsAround(43, 9);
  std::vector<Projection> many;
  projector().projectMany(scene, camera, poses, config.limits, many);
  for (std::size_t k : {0u, 39u, 40u, 42u}) {  // the first batch's ends and the second batch
    const Projection one = projector().project(scene, camera, poses[k], config.limits);
    EXPECT_EQ(many[k].face_id, one.face_id) << "pose " << k;
    EXPECT_EQ(many[k].flags, one.flags) << "pose " << k;
  }
  const auto warm = projector().stats();
  projector().projectMany(scene, camera, poses, config.limits, many);
  EXPECT_EQ(projector().stats().allocations, warm.allocations);
  EXPECT_EQ(projector().stats().submissions, warm.submissions + 2);  // two atlases, not 43 round trips
  std::vector<Eigen::Isometry3d> bad = poses;
  bad[5].matrix()(0, 3) = std::nan("");
  EXPECT_THAT([&] { projector().projectMany(scene, camera, bad, config.limits, many); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("pose 5")));
}

TEST_F(ProjectorTest, ReusesBuffersAndGrowsForLargerModels) {
  const Eigen::Isometry3d T = lookAt({0.1, -0.4, 0.8}, {0, 0, 0});
  const BRep small = facet::testing::randomScene(2, 3);
  std::vector<brep::shapes::TableObject> many;
  for (int i = 0; i < 400; ++i) {
    many.push_back({brep::Polygon2{brep::shapes::rectangle(0.02, 0.02), {}}, 0.03, -0.4 + 0.04 * (i % 20),
                    -0.4 + 0.04 * (i / 20), 0.0, std::nullopt});
  }
  const BRep large = BRep::build(brep::shapes::tableScene(1.0, 1.0, many));
  (void)projector().projectPair(small, small, config.camera, T, config.limits);
  const auto warm = projector().stats().allocations;
  for (int i = 0; i < 3; ++i) (void)projector().projectPair(small, small, config.camera, T, config.limits);
  EXPECT_EQ(projector().stats().allocations, warm);
  const Projection p = projector().project(large, config.camera, T, config.limits);  // outgrows the buffers
  EXPECT_GT(projector().stats().allocations, warm);
  if (kLargeReference) expectAgreement(p, projectReference(large, config.camera, T, config.limits), "400 boxes");
  const auto grown = projector().stats().allocations;
  (void)projector().projectPair(large, small, config.camera, T, config.limits);
  EXPECT_EQ(projector().stats().allocations, grown);
}

// The comparison fails on each thing it is there to catch; what the rasterisers differ by is far
// below each of these (see AgreementBounds).
TEST(ProjectionAgreement, CatchesALostFaceAMovedEdgeLostMeasurabilityAndScatter) {
  const sensor::SensorConfig config = sensor::nominalEnsensoN10();
  const BRep scene = facet::testing::randomScene(3, 10);
  const Projection p = projectReference(scene, config.camera, lookAt({0.1, -0.6, 0.7}, {0, 0, 0}), config.limits);
  ASSERT_EQ(facet::testing::compareProjections(p, p).violations, "");
  std::map<brep::FaceId, std::size_t> pixels, measurable;
  for (std::size_t k = 0; k < p.face_id.size(); ++k) {
    ++pixels[p.face_id[k]];
    measurable[p.face_id[k]] += p.measurable(k) ? 1 : 0;
  }
  const brep::FaceId table = scene.faces().front().id;
  // A face too small for the shares to notice its loss (here a wall of 27 px), the smallest
  // measurable face, and one of over 1000 px (here 1563).
  brep::FaceId tiny = brep::kNoFace, small = brep::kNoFace, large = brep::kNoFace;
  for (const auto& [face, n] : pixels) {
    if (face == table || face == brep::kNoFace) continue;
    if (n >= 5 && n <= 50) tiny = face;
    if (measurable[face] > 0 && (small == brep::kNoFace || measurable[face] < measurable[small])) small = face;
    if (measurable[face] > 1000 && large == brep::kNoFace) large = face;
  }
  ASSERT_NE(tiny, brep::kNoFace);
  ASSERT_NE(small, brep::kNoFace);
  ASSERT_NE(large, brep::kNoFace);
  // only_per_face: the shares alone (what the tests checked before) would have let it pass.
  auto expectCaught = [&](const Projection& broken, const std::string& what, const std::string& message,
                          bool only_per_face = false) {
    const std::string violations = facet::testing::compareProjections(p, broken).violations;
    EXPECT_NE(violations.find(message), std::string::npos) << what << ": " << violations;
    if (only_per_face) {
      EXPECT_EQ(violations.find("agree on"), std::string::npos) << what << ": " << violations;
    }
  };
  Projection lost = p;  // the tiny face drawn as the table
  for (std::size_t k = 0; k < p.face_id.size(); ++k) lost.face_id[k] = p.face_id[k] == tiny ? table : p.face_id[k];
  expectCaught(lost, "lost face", "present in one only", true);
  Projection moved = p;  // 2 % of a large face given to its background
  std::size_t moved_px = 0;
  for (std::size_t k = 0; k < p.face_id.size() && moved_px < pixels[large] / 50 + 5; ++k) {
    if (p.face_id[k] == large) {
      moved.face_id[k] = table;
      ++moved_px;
    }
  }
  expectCaught(moved, "moved edge", "beyond the bound", true);
  Projection unmeasurable = p;  // a face's measurability lost, its pixels kept
  for (std::size_t k = 0; k < p.face_id.size(); ++k)
    if (p.face_id[k] == small && p.measurable(k)) unmeasurable.flags[k] = kTooSmall;
  expectCaught(unmeasurable, "lost measurability", "measurable in one only");
  Projection scattered = p;  // 100 table pixels, one in 1000 of it: no face count notices
  std::size_t scattered_px = 0;
  for (std::size_t k = 0; k < p.face_id.size() && scattered_px < 100; k += 97) {
    if (p.face_id[k] == table) {
      scattered.face_id[k] = brep::kNoFace;
      scattered.flags[k] = 0;
      ++scattered_px;
    }
  }
  expectCaught(scattered, "scattered pixels", "face IDs agree on");
  expectCaught(scattered, "scattered pixels", "flags agree on");
}

TEST(SensorConfig, LoadsTheShippedN10FileAndRefusesBadOnes) {
  const auto c = sensor::loadSensorConfig(std::filesystem::path(FACET_SOURCE_DIR) / "calib/ensenso_n10.json");
  EXPECT_EQ(c.camera.left.width, 752);
  EXPECT_EQ(c.camera.left.height, 480);
  EXPECT_TRUE(c.nominal);
  EXPECT_NEAR(c.limits.incidence_max_rad, std::numbers::pi / 3, 1e-12);
  const auto bad = std::filesystem::temp_directory_path() / "facet_bad_sensor.json";
  std::ofstream(bad)
      << R"({"camera": {"width": 752, "height": 480, "fx": -1, "fy": 580, "cx": 1, "cy": 1}, "baseline_m": 0.1})";
  EXPECT_THROW((void)sensor::loadSensorConfig(bad), Error);
  std::ofstream(bad) << R"({"camera": {"width": 752})";
  EXPECT_THROW((void)sensor::loadSensorConfig(bad), Error);
}

// makeProjector is the one place that picks a backend: the CPU one when asked, Vulkan otherwise, and
// the CPU reference in Vulkan's place only with cpu_fallback.
TEST(MakeProjector, PicksTheBackendOnceAndFallsBackOnlyWhenAsked) {
  const sensor::SensorConfig config = sensor::nominalEnsensoN10();
  const brep::BRep scene = brep::BRep::build(brep::shapes::box({0.2, 0.2, 0.2}));
  const Eigen::Isometry3d T = lookAt({0.1, -0.6, 0.7}, {0, 0, 0});

  const auto cpu = makeProjector({.backend = Backend::kCpu});
  EXPECT_EQ(cpu->backend(), Backend::kCpu);
  EXPECT_EQ(cpu->deviceName(), "cpu-reference");
  const Projection ref = projectReference(scene, config.camera, T, config.limits);
  const Projection p = cpu->project(scene, config.camera, T, config.limits);
  EXPECT_EQ(p.face_id, ref.face_id);
  EXPECT_EQ(p.flags, ref.flags);

  const auto vulkan = makeProjector({.validation = true});
  EXPECT_EQ(vulkan->backend(), Backend::kVulkan);
  EXPECT_FALSE(vulkan->deviceName().empty());

  const ProjectorOptions missing{.device_name = "no such device"};
  try {
    (void)makeProjector(missing);
    ADD_FAILURE() << "a device that does not exist was opened";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kBackend) << e.what();
    EXPECT_THAT(std::string(e.what()), ::testing::HasSubstr("cpu_fallback"));
  }
  ProjectorOptions fallback = missing;
  fallback.cpu_fallback = true;
  const auto stand_in = makeProjector(fallback);
  EXPECT_EQ(stand_in->backend(), Backend::kCpu);
  EXPECT_THAT(stand_in->deviceName(), ::testing::HasSubstr("cpu-reference (fallback: "));
  EXPECT_EQ(backendFromString(toString(Backend::kVulkan)), Backend::kVulkan);
  EXPECT_EQ(backendFromString("cpu"), Backend::kCpu);
  EXPECT_THROW((void)backendFromString("opengl"), Error);
}

// The nominal N10 lives in two forms, the shipped file and the C++ default that needs no file: they
// must be the same camera, the same rig and the same limits.
TEST(SensorConfig, TheNominalN10DefaultIsTheShippedFile) {
  const auto file = sensor::loadSensorConfig(std::filesystem::path(FACET_SOURCE_DIR) / "calib/ensenso_n10.json");
  const auto code = sensor::nominalEnsensoN10();
  EXPECT_EQ(code.camera.left, file.camera.left);
  EXPECT_EQ(code.camera.right, file.camera.right);
  EXPECT_TRUE(code.camera.T_left_right.isApprox(file.camera.T_left_right, 1e-15));
  EXPECT_EQ(code.limits.range_min_m, file.limits.range_min_m);
  EXPECT_EQ(code.limits.range_max_m, file.limits.range_max_m);
  EXPECT_NEAR(code.limits.incidence_max_rad, file.limits.incidence_max_rad, 1e-12);
  EXPECT_EQ(code.limits.stereo_check, file.limits.stereo_check);
  EXPECT_EQ(code.limits.stereo_depth_tol_m, file.limits.stereo_depth_tol_m);
  EXPECT_EQ(code.limits.min_face_pixels, file.limits.min_face_pixels);
  EXPECT_EQ(code.nominal, file.nominal);
}

}  // namespace
}  // namespace facet::gpu
