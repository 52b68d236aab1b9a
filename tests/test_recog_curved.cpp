// The curved models (the can, the mug and the bowl: tessellated surfaces) in the recogniser: the pose
// error of a surface of revolution, a can and a bowl alone on the table seen from three sides, and a
// mug whose turn one view decides only through its measured depth, where it saw the handle.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "facet/recog/recognizer.hpp"
#include "facet/recon/cloud.hpp"
#include "facet/sim/objects.hpp"
#include "facet/sim/recog_scene.hpp"
#include "facet/sim/recognizer.hpp"

using namespace facet;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

const brep::ObjectDatabase& everyModel() {
  static const brep::ObjectDatabase db = sim::builtinObjects();
  return db;
}

const recog::Recognizer& recognizer() {
  static const recog::Recognizer r(everyModel());
  return r;
}

sim::SimulatedN10& simSensor() {
  static sim::SimulatedN10 s(sim::nominalSimSensor(), gpu::ProjectorOptions{.backend = gpu::Backend::kCpu});
  return s;
}

// The view's B-Rep and φ(C); with `measured`, the capture's depth too (as the tracker gives it).
std::vector<recog::Recognition> recognizeInView(const sim::SceneView& v, bool measured = false) {
  static const auto projector = gpu::makeProjector({.backend = gpu::Backend::kCpu});
  const auto& sensor = simSensor().config().sensor;
  const scene::Projection current =
      projector->project(v.reconstruction.brep, sensor.camera, v.T_world_cam, sensor.limits);
  std::vector<float> depth;
  if (measured) recon::depthOf(v.capture.cloud, depth);
  const recog::ViewEvidence view{&current, sensor.camera.left, v.T_world_cam, depth};
  return recognizer().recognize(v.reconstruction.brep, std::nullopt, &view);
}

recog::PoseError errorOf(const recog::Recognition& r, const sim::SceneObject& o) {
  return recog::poseError(r.hypothesis.T_world_model, sim::place(o, everyModel()).T_world_object,
                          recognizer().symmetries(o.model), recognizer().referencePoint(o.model));
}

Eigen::Isometry3d turned(const Eigen::Isometry3d& T, const Eigen::Vector3d& axis, double angle_rad) {
  Eigen::Isometry3d R = Eigen::Isometry3d::Identity();
  R.linear() = Eigen::AngleAxisd(angle_rad, axis).toRotationMatrix();
  return T * R;
}

}  // namespace

// A can and a bowl turn about their axis unseen: only where the axis points counts. A 28-sided prism
// and the mug (its handle) keep their turn.
TEST(RecogRevolution, OnlyTheAxisOfASurfaceOfRevolutionCounts) {
  const auto& db = everyModel();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0.1, 0.2, 0.0);
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ(), x = Eigen::Vector3d::UnitX();
  for (const char* name : {"can", "bowl"}) {
    const auto group = recog::symmetryGroup(db.at(name).brep);
    ASSERT_TRUE(recog::revolutionAxis(group).has_value()) << name;
    const Eigen::Vector3d ref = recognizer().referencePoint(name);
    // Half a facet's turn: the largest error modulo the tessellation's symmetry alone.
    EXPECT_LT(recog::poseError(turned(T, z, 4.5 * kDeg), T, group, ref).rotation_rad, 1e-9) << name;
    EXPECT_NEAR(recog::poseError(turned(T, x, 2.0 * kDeg), T, group, ref).rotation_rad, 2.0 * kDeg, 1e-9) << name;
  }
  for (const char* name : {"prism_28", "mug", "prism_16"}) {
    const auto group = recog::symmetryGroup(db.at(name).brep);
    EXPECT_FALSE(recog::revolutionAxis(group).has_value()) << name;
    const double e =
        recog::poseError(turned(T, z, 5.0 * kDeg), T, group, recognizer().referencePoint(name)).rotation_rad;
    EXPECT_NEAR(e, 5.0 * kDeg, 1e-9) << name;
  }
}

// The can and the bowl alone on the table at three turns, each seen from a different side: at least
// two of the three views name each, every hypothesis right (5 mm, 3° of its axis), none of another
// model.
TEST(RecogCurved, ACanAndABowlAloneAreRecognised) {
  const auto views = sim::viewsAround(3);
  for (const char* name : {"can", "bowl"}) {
    int right = 0;
    for (int k = 0; k < 3; ++k) {
      sim::SceneState state;
      state.objects.push_back({"o", name, {0.01 * k, 0.08, 0.7 * k}, 0});
      const auto v = sim::captureView(state, everyModel(), simSensor(), views[static_cast<std::size_t>(k)], 31 + k);
      for (const auto& r : recognizeInView(v)) {
        ASSERT_EQ(r.hypothesis.model, name) << "view " << k;
        const auto e = errorOf(r, state.objects[0]);
        EXPECT_LE(e.translation_m, 0.005) << name << " view " << k;
        EXPECT_LE(e.rotation_rad, 3.0 * kDeg) << name << " view " << k;
        ++right;
      }
    }
    fmt::print("{}: named in {} of 3 views\n", name, right);
    EXPECT_GE(right, 2) << name;
  }
}

namespace {

// A mug at eight turns, seen from one side (with `measured`, the view's depth too): any hypothesis
// must be the mug at its turn, within 3° and 5 mm. Per turn, how many were named and how far (°)
// the handle (model +x) points away from the camera.
struct MugTurn {
  std::size_t named = 0;
  double away_deg = 0.0;
};
std::vector<MugTurn> mugAtEightTurns(bool measured) {
  const auto views = sim::viewsAround(4);
  const Eigen::Vector2d to_eye = (views[0].translation().head<2>() - Eigen::Vector2d(0.0, 0.08)).normalized();
  std::vector<MugTurn> out;
  for (int k = 0; k < 8; ++k) {
    sim::SceneState state;
    const double yaw = 2.0 * std::numbers::pi * k / 8.0 + 0.3;
    state.objects.push_back({"m", "mug", {0.0, 0.08, yaw}, 0});
    const auto v = sim::captureView(state, everyModel(), simSensor(), views[0], 71 + k);
    const auto found = recognizeInView(v, measured);
    for (const auto& r : found) {
      const auto e = errorOf(r, state.objects[0]);
      EXPECT_EQ(r.hypothesis.model, "mug") << "turn " << k;
      EXPECT_LE(e.rotation_rad, 3.0 * kDeg) << "turn " << k << ": named " << e.rotation_rad / kDeg << " deg off";
      EXPECT_LE(e.translation_m, 0.005) << "turn " << k;
    }
    const Eigen::Vector2d handle(std::cos(yaw), std::sin(yaw));
    out.push_back({found.size(), std::acos(std::clamp(handle.dot(to_eye), -1.0, 1.0)) / kDeg});
  }
  return out;
}

}  // namespace

// One view reconstructs the mug's top and a few patches of its body, never its handle (its strips
// are narrower than a face the reconstruction keeps, and from the front its sides are seen edge-on),
// so every turn explains those faces about as well. Without the view's depth it must not be named at
// a wrong turn: undecided, it stays unnamed.
TEST(RecogCurved, AMugWhoseTurnTheViewDoesNotDecideIsNotNamedWrong) {
  std::size_t named = 0;
  for (const MugTurn& t : mugAtEightTurns(false)) named += t.named;
  fmt::print("mug: named in {} of 8 views\n", named);
}

// The same eight turns with the view's measured depth (ViewEvidence::measured_depth): where the
// camera measured the handle (it points less than 115° away from the camera), the turn whose handle
// is there wins and the mug is named at it; where the body hides the handle (beyond 145°), every
// turn that hides it is as good, and the mug stays unnamed. Never at a wrong turn.
TEST(RecogCurved, TheMeasuredDepthDecidesAMugsTurnWhereItSawTheHandle) {
  const std::vector<MugTurn> turns = mugAtEightTurns(true);
  for (std::size_t k = 0; k < turns.size(); ++k) {
    const MugTurn& t = turns[k];
    fmt::print("mug turn {} (handle {:.0f} deg from the camera): named {}\n", k, t.away_deg, t.named);
    if (t.away_deg < 115.0) {
      EXPECT_EQ(t.named, 1u) << "turn " << k << ": the view measured the handle";
    }
    if (t.away_deg > 145.0) {
      EXPECT_EQ(t.named, 0u) << "turn " << k << ": the body hides the handle";
    }
  }
}
