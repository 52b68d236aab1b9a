// The view planner: reachable candidates, what the score counts (a face hidden behind a panel is
// looked at, a hypothesis' missing wall draws the view, the table is covered), exclusion near objects,
// the stop, and the Vulkan scores against the CPU reference's.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "facet/brep/geometry.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/calib/hand_eye_sim.hpp"
#include "facet/core/error.hpp"
#include "facet/nbv/planner.hpp"
#include "facet/sim/objects.hpp"

namespace facet::nbv {
namespace {

using brep::BRep;
using brep::shapes::TableObject;

// The table of the simulation: 1.2 m × 0.8 m, its near edge 0.25 m in front of the LWR 4's base.
constexpr double kTableX = 1.2, kTableY = 0.8;

robot::RobotSetup robot() {
  robot::RobotSetup r;
  r.T_flange_cam = robot::nominalFlangeCam();
  r.T_world_base = Eigen::Translation3d(0.0, -0.65, 0.0) * Eigen::Isometry3d::Identity();
  return r;
}

TableObject boxAt(double sx, double sy, double h, double x, double y, std::uint32_t id) {
  return TableObject{brep::Polygon2{brep::shapes::rectangle(sx, sy), {}}, h, x, y, 0.0, id};
}

BRep scene(const std::vector<TableObject>& objects) {
  return BRep::build(brep::shapes::tableScene(kTableX, kTableY, objects));
}

// The candidates are computed once for the binary (the inverse kinematics takes a while).
const std::vector<Candidate>& candidates() {
  static const std::vector<Candidate> c = reachableCandidates(robot(), scene({}), sensor::nominalEnsensoN10().limits);
  return c;
}

gpu::Projector& vulkan() {
  static gpu::VulkanProjector p({.validation = true});
  return p;
}

class PlannerTest : public ::testing::Test {
 protected:
  sensor::SensorConfig sensor = sensor::nominalEnsensoN10();
  brep::ObjectDatabase database;
  std::vector<recog::Recognition> none;
  void TearDown() override {
    const auto messages = vulkan().validationMessages();
    ASSERT_TRUE(messages.empty()) << "Vulkan validation: " << messages.front();
  }
  Plan planOn(Planner& planner, const BRep& world, const std::vector<recog::Recognition>& recognitions) {
    return planner.plan(PlanInputs{world, recognitions, database, candidates().front().q_rad});
  }
  // Measurable pixels of the faces of object `id` from candidate `c` at the planner's resolution.
  std::uint32_t pixelsOf(const Planner& planner, const BRep& world, std::uint32_t id, std::size_t c) {
    const scene::Projection p =
        vulkan().project(world, planner.camera(), planner.candidates()[c].T_world_cam, planner.limits());
    std::uint32_t n = 0;
    for (std::size_t f = 0; f < world.faces().size(); ++f)
      n += world.faces()[f].hypothesis == id ? p.face_pixels[f] : 0;
    return n;
  }
};

// The hypothesis of the 10 cm cube (object 1) at (0.1, 0.05) on the table, explaining the world's
// faces of that object, confirmed in two views (confident).
recog::Recognition confidentCube(const BRep& world) {
  recog::Recognition r;
  r.hypothesis = {1, "cube", Eigen::Translation3d(0.1, 0.05, 0.0) * Eigen::Isometry3d::Identity()};
  for (const auto& f : world.faces()) {
    if (f.hypothesis == 1u) r.explained_faces.push_back(f.id);
  }
  std::sort(r.explained_faces.begin(), r.explained_faces.end());
  r.views = 2;
  return r;
}

TEST(Candidates, AreReachableAndLookAtTheTableFromWithinTheRange) {
  const auto& cs = candidates();
  ASSERT_GE(cs.size(), 40u);  // 64 asked for; the far side of the table is out of reach for some
  EXPECT_LE(cs.size(), 64u);
  const robot::RobotSetup r = robot();
  const auto limits = sensor::nominalEnsensoN10().limits;
  for (const auto& c : cs) {
    const robot::ReachedView v = robot::viewFromJoints(r, c.q_rad);  // throws outside the joint limits
    EXPECT_LT((v.T_world_cam.translation() - c.T_world_cam.translation()).norm(), 1e-3) << c.label;
    const Eigen::Vector3d axis = c.T_world_cam.linear().col(2);
    const Eigen::Vector3d to_target = c.target - c.T_world_cam.translation();
    EXPECT_GT(axis.dot(to_target.normalized()), std::cos(0.5 * std::numbers::pi / 180.0)) << c.label;
    EXPECT_GT(to_target.norm(), limits.range_min_m) << c.label;
    EXPECT_LT(to_target.norm(), limits.range_max_m) << c.label;
    EXPECT_GE(c.T_world_cam.translation().z(), 0.40 - 1e-9) << c.label;
  }
  EXPECT_THAT([] { (void)reachableCandidates(robot(), scene({}), sensor::nominalEnsensoN10().limits, {.count = 0}); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("count must be positive")));
  robot::RobotSetup far = robot();
  far.T_world_base.translation().y() = -5.0;  // the arm stands 4.6 m from the table
  EXPECT_THAT([&] { (void)reachableCandidates(far, scene({}), sensor::nominalEnsensoN10().limits, {.count = 4}); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("reaches none")));
}

TEST_F(PlannerTest, RefusesACandidateTheArmDoesNotReach) {
  std::vector<Candidate> cs{candidates().front()};
  cs[0].q_rad(1) = 2.5;  // joint 2 beyond ±120°
  EXPECT_THAT([&] { Planner(PlannerParams{}, cs, robot(), sensor, vulkan()); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("joint 2")));
  cs = {candidates().front()};
  cs[0].T_world_cam.translation().x() += 0.05;  // a pose its joint angles do not give
  EXPECT_THAT([&] { Planner(PlannerParams{}, cs, robot(), sensor, vulkan()); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("do not give its pose")));
  EXPECT_THAT([&] { Planner({.scale = 0.0}, candidates(), robot(), sensor, vulkan()); },
              ::testing::ThrowsMessage<Error>(::testing::HasSubstr("scale")));
}

TEST_F(PlannerTest, LooksBehindThePanelAtTheFaceItHides) {
  // A 30 cm tall panel in front of a small box: from the first views (in front, low) the box is
  // hidden, and the panel's front is confirmed (measured twice).
  const BRep world = scene({boxAt(0.30, 0.02, 0.30, 0.0, -0.05, 1), boxAt(0.08, 0.08, 0.08, 0.0, 0.10, 2)});
  Planner planner(PlannerParams{}, candidates(), robot(), sensor, vulkan());
  planner.observe(world, sensor::lookAt({0.0, -0.60, 0.45}, {0.0, 0.10, 0.0}));
  planner.observe(world, sensor::lookAt({0.05, -0.62, 0.42}, {0.0, 0.10, 0.0}));
  for (const auto& f : world.faces()) {
    if (f.hypothesis == 2u) {
      EXPECT_EQ(planner.timesSeen(f.id), 0) << "box face " << f.id << " should be hidden";
    }
    if (f.hypothesis == 1u && f.plane.normal.y() < -0.9) {  // the panel's front
      EXPECT_EQ(planner.timesSeen(f.id), 2);
    }
  }
  const Plan plan = planOn(planner, world, none);
  ASSERT_TRUE(plan.best);
  EXPECT_FALSE(plan.stop);
  EXPECT_GE(pixelsOf(planner, world, 2, *plan.best), 20u) << plan.reason;
  // And it is among the views that see the box well: at least half of the most any candidate sees.
  std::uint32_t most = 0;
  for (std::size_t c = 0; c < planner.candidates().size(); ++c) most = std::max(most, pixelsOf(planner, world, 2, c));
  EXPECT_GE(pixelsOf(planner, world, 2, *plan.best), most / 2) << plan.reason;
}

TEST_F(PlannerTest, APoseThatMeasuredAFaceEarnsNothingMoreForIt) {
  // One box, measured once from the candidate that sees it best: its faces wait for a second view,
  // and are not recognised. That candidate's view would measure them again as it did, so only the
  // others earn for them (a view the arm reports 1 cm and 1° off is the same view).
  const BRep world = scene({boxAt(0.1, 0.1, 0.1, 0.0, 0.05, 1)});
  Planner planner(PlannerParams{}, candidates(), robot(), sensor, vulkan());
  std::size_t a = 0;
  for (std::size_t c = 1; c < candidates().size(); ++c) {
    if (pixelsOf(planner, world, 1, c) > pixelsOf(planner, world, 1, a)) a = c;
  }
  const Eigen::Isometry3d reported = candidates()[a].T_world_cam * Eigen::Translation3d(0.01, 0.0, 0.0) *
                                     Eigen::AngleAxisd(std::numbers::pi / 180.0, Eigen::Vector3d::UnitX());
  planner.observe(world, reported);
  const std::size_t other = a == 0 ? 1 : 0;  // the arm stands elsewhere, so a is not the current view
  const Plan plan = planner.plan(PlanInputs{world, none, database, candidates()[other].q_rad});
  EXPECT_GE(plan.waiting_faces, 2u) << plan.reason;
  EXPECT_LT(plan.scores[a].waiting, 0.5) << "candidate " << candidates()[a].label;
  EXPECT_LT(plan.scores[a].unrecognised, 0.25) << "candidate " << candidates()[a].label;
  ASSERT_TRUE(plan.best);
  EXPECT_NE(*plan.best, a) << plan.reason;
  EXPECT_GE(plan.scores[*plan.best].waiting, 1.0) << plan.reason;
  // Another candidate that measures the box earns for its faces.
  std::size_t earning = 0;
  for (std::size_t c = 0; c < candidates().size(); ++c) earning += c != a && plan.scores[c].waiting >= 1.0 ? 1 : 0;
  EXPECT_GE(earning, 3u);
}

TEST_F(PlannerTest, FacesNearAChangeWaitAgain) {
  const BRep before = scene({boxAt(0.1, 0.1, 0.1, 0.0, 0.0, 1), boxAt(0.1, 0.1, 0.1, -0.4, 0.2, 2)});
  Planner planner(PlannerParams{}, candidates(), robot(), sensor, vulkan());
  const Eigen::Isometry3d T = sensor::lookAt({0.0, -0.55, 0.6}, {-0.1, 0.05, 0.0});
  planner.observe(before, T);
  planner.observe(before, T);
  // A box is put down 3 cm right of box 1; box 2, 40 cm away, is not near the change.
  std::vector<brep::FaceInput> faces = before.faceInputs();
  for (auto& f :
       brep::shapes::box({0.06, 0.06, 0.06}, Eigen::Isometry3d(Eigen::Translation3d(0.11, 0.0, 0.0)), false)) {
    faces.push_back(std::move(f));
  }
  const BRep after = BRep::build(faces);
  planner.observe(before, after, T);
  int near = 0, far = 0;
  for (const auto& f : after.faces()) {
    if (f.working_surface || planner.timesSeen(f.id) == 0) continue;  // not measured from T
    if (f.hypothesis == 2u) {
      EXPECT_EQ(planner.timesSeen(f.id), 3) << "face " << f.id << " of the far box";
      ++far;
    } else {
      EXPECT_EQ(planner.timesSeen(f.id), 1) << "face " << f.id << " of box 1 or the new box";
      ++near;
    }
  }
  EXPECT_GE(near, 4);  // box 1's top and front, the new box's top and front at least
  EXPECT_GE(far, 2);
}

TEST_F(PlannerTest, ConfirmedFacesNotLookedAtLatelyGoStaleButDoNotKeepItGoing) {
  const BRep world = scene({boxAt(0.1, 0.1, 0.1, -0.3, 0.0, 1), boxAt(0.1, 0.1, 0.1, 0.3, 0.0, 2)});
  Planner planner(PlannerParams{}, candidates(), robot(), sensor, vulkan());
  const Eigen::Isometry3d left = sensor::lookAt({-0.3, -0.45, 0.55}, {-0.3, 0.0, 0.0});
  const Eigen::Isometry3d right = sensor::lookAt({0.3, -0.45, 0.55}, {0.3, 0.0, 0.0});
  planner.observe(world, left);
  planner.observe(world, left);
  for (int k = 0; k < 3; ++k) planner.observe(world, right);  // box 1 not measured for three views
  const Plan plan = planOn(planner, world, none);
  EXPECT_GE(plan.stale_faces, 2u) << plan.reason;
  std::size_t stale_box1 = 0;
  for (const auto& f : world.faces()) {
    if (f.hypothesis == 1u && planner.timesSeen(f.id) == 2) ++stale_box1;
  }
  EXPECT_EQ(plan.stale_faces, stale_box1) << "only box 1's confirmed faces are stale";
  ASSERT_TRUE(plan.best);
  EXPECT_GT(plan.scores[*plan.best].stale, 0.0) << plan.reason;
}

TEST_F(PlannerTest, AMissingWallOfAHypothesisDrawsTheView) {
  // The world lacks the box's -x wall (never measured); the hypothesis (a 10 cm cube) predicts it.
  database.add(brep::ObjectModel{.name = "cube", .brep = BRep::build(brep::shapes::box({0.1, 0.1, 0.1}))});
  const BRep full = scene({boxAt(0.1, 0.1, 0.1, 0.1, 0.05, 1)});
  std::vector<brep::FaceInput> kept;
  for (const auto& f : full.faceInputs()) {
    const bool back = f.hypothesis == 1u && f.plane && f.plane->normal.x() < -0.9;
    if (!back) kept.push_back(f);
  }
  const BRep world = BRep::build(kept);
  const recog::Recognition r = confidentCube(world);
  Planner planner(PlannerParams{}, candidates(), robot(), sensor, vulkan());
  const Plan plan = planOn(planner, world, {r});
  EXPECT_EQ(plan.predicted_faces, 1u) << "the -x wall (the bottom is left out; the rest is in the world)";
  EXPECT_EQ(plan.unrecognised_faces, 0u);
  recog::Recognition once = r;
  once.views = 1;  // found in one view only: not yet confident, its faces still count as unrecognised
  EXPECT_EQ(planOn(planner, world, {once}).unrecognised_faces, 4u);  // top and three walls
  ASSERT_TRUE(plan.best);
  const Eigen::Vector3d view =
      plan.scores.size() ? planner.candidates()[*plan.best].T_world_cam.linear().col(2) : Eigen::Vector3d();
  EXPECT_GT(plan.scores[*plan.best].predicted, 0.0) << plan.reason;
  EXPECT_GT(view.x(), 0.0) << "a view looking along +x at the missing -x wall: " << plan.reason;
}

// A mug's handle is strips 8 to 9 mm wide: with the border a reconstruction loses, each of its faces
// is below the area the reconstruction keeps, so none is predicted (no view would ever make it
// present, and the planner would look for it for ever). The cube's walls are, and so are the mug's
// top (its side's facets are left out as a curve's).
TEST_F(PlannerTest, AFaceNoReconstructionKeepsIsNotPredicted) {
  const brep::ObjectDatabase objects = sim::builtinObjects();
  const brep::ObjectModel& mug = objects.at("mug");
  Planner planner(PlannerParams{}, candidates(), robot(), sensor, vulkan());
  std::size_t handle = 0;
  for (std::size_t f = 0; f < mug.brep.faces().size(); ++f) {
    const brep::FacePolygon fp = brep::facePolygon(mug.brep, static_cast<brep::Index>(f));
    double r = 0.0;  // farthest from the axis; the body's radius is 45 mm
    for (const auto& v : fp.polygon.outer) r = std::max(r, fp.frame.toWorld(v).head<2>().norm());
    if (r <= 0.047) continue;
    ++handle;
    EXPECT_FALSE(planner.reconstructable(mug.brep, f)) << "handle face " << f;
  }
  EXPECT_EQ(handle, 8u);
  const BRep cube = BRep::build(brep::shapes::box({0.1, 0.1, 0.1}));
  for (std::size_t f = 0; f < cube.faces().size(); ++f) EXPECT_TRUE(planner.reconstructable(cube, f));
  database.add(mug);
  recog::Recognition r;
  r.hypothesis = {1, "mug", Eigen::Translation3d(0.1, 0.05, 0.0) * Eigen::Isometry3d::Identity()};
  r.views = 2;
  const BRep world = scene({});
  const BRep predicted = planner.predictedFaces(PlanInputs{world, {r}, database, candidates().front().q_rad});
  ASSERT_EQ(predicted.faces().size(), 1u) << "the mug's top alone";
  EXPECT_GT(predicted.faces().front().plane.normal.z(), 0.99);
}

TEST_F(PlannerTest, NeverChoosesACandidateInsideOrAgainstAnObject) {
  const BRep world = scene({boxAt(0.08, 0.08, 0.08, 0.0, 0.10, 2)});
  Planner planner(PlannerParams{}, candidates(), robot(), sensor, vulkan());
  const Plan free = planOn(planner, world, none);
  ASSERT_TRUE(free.best);
  const Eigen::Vector3d eye = planner.candidates()[*free.best].T_world_cam.translation();
  // A column standing up to 2 cm below the best candidate's eye (open at its foot, clear of the table).
  std::vector<brep::FaceInput> faces = scene({boxAt(0.08, 0.08, 0.08, 0.0, 0.10, 2)}).faceInputs();
  for (auto& f : brep::shapes::box({0.05, 0.05, eye.z() - 0.07},
                                   Eigen::Isometry3d(Eigen::Translation3d(eye.x(), eye.y(), 0.05)), false)) {
    faces.push_back(std::move(f));
  }
  const BRep blocked = BRep::build(faces);
  const Plan plan = planOn(planner, blocked, none);
  EXPECT_TRUE(plan.scores[*free.best].excluded);
  ASSERT_TRUE(plan.best);
  EXPECT_NE(*plan.best, *free.best);
  for (std::size_t c = 0; c < plan.scores.size(); ++c) {
    if (plan.scores[c].excluded) {
      EXPECT_NE(c, *plan.best);
    }
  }
  Planner boxed({.clearance_m = 10.0}, candidates(), robot(), sensor, vulkan());
  const Plan none_left = planOn(boxed, world, none);
  EXPECT_FALSE(none_left.best);
  EXPECT_TRUE(none_left.stop);
  EXPECT_THAT(none_left.reason, ::testing::HasSubstr("excluded"));
}

TEST_F(PlannerTest, NeverChoosesTheViewTheArmIsAt) {
  const BRep world = scene({boxAt(0.08, 0.08, 0.08, 0.0, 0.10, 2)});
  Planner planner(PlannerParams{}, candidates(), robot(), sensor, vulkan());
  const Plan first = planOn(planner, world, none);
  ASSERT_TRUE(first.best);
  const std::size_t at = *first.best;
  planner.observe(world, planner.candidates()[at].T_world_cam);  // the arm went there and looked
  const Plan next = planner.plan(PlanInputs{world, none, database, planner.candidates()[at].q_rad});
  EXPECT_TRUE(next.scores[at].current);
  ASSERT_TRUE(next.best);
  EXPECT_NE(*next.best, at) << next.reason;
}

TEST_F(PlannerTest, StopsOnceEveryFaceIsConfirmedRecognisedAndTheTableCovered) {
  const BRep world = scene({boxAt(0.1, 0.1, 0.1, 0.1, 0.05, 1)});
  database.add(brep::ObjectModel{.name = "cube", .brep = BRep::build(brep::shapes::box({0.1, 0.1, 0.1}))});
  const recog::Recognition r = confidentCube(world);
  Planner planner(PlannerParams{}, candidates(), robot(), sensor, vulkan());
  const Plan before = planOn(planner, world, {r});
  EXPECT_FALSE(before.stop);
  EXPECT_GT(before.waiting_faces, 0u);
  EXPECT_NEAR(before.unseen_table_share, 1.0, 1e-9);
  // Follow the planner: every chosen view is observed, until it stops (within 20 views).
  int views = 0;
  Plan plan = before;
  while (!plan.stop && views < 20) {
    const Candidate& there = planner.candidates()[*plan.best];
    planner.observe(world, there.T_world_cam);
    ++views;
    plan = planner.plan(PlanInputs{world, {r}, database, there.q_rad});
  }
  EXPECT_TRUE(plan.stop) << plan.reason;
  // What still waits, no candidate measures (the box's far +y wall is out of the arm's reach).
  for (const auto& f : world.faces()) {
    if (f.working_surface || planner.timesSeen(f.id) >= 2) continue;
    for (std::size_t c = 0; c < planner.candidates().size(); ++c) {
      const scene::Projection p =
          vulkan().project(world, planner.camera(), planner.candidates()[c].T_world_cam, planner.limits());
      EXPECT_LT(p.face_pixels[world.findFace(f.id)], static_cast<std::uint32_t>(planner.limits().min_face_pixels))
          << "face " << f.id << " waits, yet candidate " << c << " measures it";
    }
  }
  EXPECT_LE(plan.waiting_faces, 1u) << plan.reason;
  EXPECT_LT(plan.unseen_table_share, 0.6) << plan.reason;  // the far side is out of reach
  EXPECT_LT(views, 20);
}

TEST_F(PlannerTest, VulkanScoresAgreeWithTheCpuReference) {
  const BRep world = scene({boxAt(0.30, 0.02, 0.30, 0.0, -0.05, 1), boxAt(0.08, 0.08, 0.08, 0.0, 0.10, 2),
                            boxAt(0.12, 0.06, 0.05, -0.25, 0.0, 3), boxAt(0.06, 0.06, 0.15, 0.3, 0.1, 4)});
  database.add(brep::ObjectModel{.name = "column", .brep = BRep::build(brep::shapes::box({0.06, 0.06, 0.15}))});
  recog::Recognition r;  // a column hypothesis 5 cm off the measured one: its faces are predicted
  r.hypothesis = {4, "column", Eigen::Translation3d(0.3, 0.15, 0.0) * Eigen::Isometry3d::Identity()};
  gpu::CpuProjector cpu;
  Planner on_gpu(PlannerParams{}, candidates(), robot(), sensor, vulkan());
  Planner on_cpu(PlannerParams{}, candidates(), robot(), sensor, cpu);
  const Eigen::Isometry3d first = sensor::lookAt({0.0, -0.60, 0.45}, {0.0, 0.10, 0.0});
  on_gpu.observe(world, first);
  on_cpu.observe(world, first);
  const Plan g = planOn(on_gpu, world, {r});
  const Plan c = planOn(on_cpu, world, {r});
  ASSERT_EQ(g.scores.size(), c.scores.size());
  EXPECT_GT(g.predicted_faces, 0u);
  double worst = 0.0;
  for (std::size_t k = 0; k < g.scores.size(); ++k) {
    worst = std::max(worst, std::abs(g.scores[k].total - c.scores[k].total));
    EXPECT_EQ(g.scores[k].excluded, c.scores[k].excluded);
  }
  // Edge pixels may fall to either face between the rasterisers; a score is a share of the image.
  EXPECT_LT(worst, 0.1) << "largest difference of a candidate's score (in faces decided)";
  ASSERT_TRUE(g.best && c.best);
  EXPECT_GT(c.scores[*g.best].total, 0.98 * c.scores[*c.best].total) << "the GPU's choice is as good on the CPU";
}

}  // namespace
}  // namespace facet::nbv
