// View-to-world registration (registration::registerView and the tracker's stage) on simulated views:
// a perturbed pose is brought back, a perturbation beyond the bound is refused with the world
// untouched, and an object that moved does not pull the view onto itself.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include "facet/brep/io.hpp"
#include "facet/calib/hand_eye.hpp"
#include "facet/core/error.hpp"
#include "facet/recon/reconstruct.hpp"
#include "facet/registration/params_json.hpp"
#include "facet/registration/registration.hpp"
#include "facet/sim/objects.hpp"
#include "facet/sim/scene.hpp"
#include "facet/sim/sensor.hpp"
#include "facet/tracker/tracker.hpp"
#include "test_util.hpp"

namespace facet {
namespace {

using testing::offsetPose;

// Camera pose a against b, in millimetres and degrees.
struct PoseError {
  double translation_mm, rotation_deg;
};
PoseError poseError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return {calib::translationErrorMm(a, b), calib::rotationErrorDeg(a, b)};
}

// A table with six objects seen from two sides; the tracker's world after the first view at its
// exact pose.
class RegistrationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    state_.objects = {{"a", "cube_60", {-0.12, 0.05, 0.3}, 0},  {"b", "box_tall", {0.10, 0.12, -0.4}, 0},
                      {"c", "l_block", {0.02, -0.10, 1.1}, 0},  {"d", "wedge", {-0.20, -0.12, 0.2}, 0},
                      {"e", "box_flat", {0.22, -0.06, 0.9}, 0}, {"f", "hex_prism", {-0.02, 0.22, 0.0}, 0}};
    sim::SimSensorConfig sensor = sim::nominalSimSensor();
    n10_ = std::make_unique<sim::SimulatedN10>(sensor);
    config_.sensor = sensor.sensor;
    config_.working_surface = sim::tableFace(state_.table);
    config_.projector.validation = true;
  }

  recon::OrganizedCloud capture(const Eigen::Isometry3d& T_true, std::uint64_t seed) {
    return n10_->capture(sim::buildTruth(state_, db_).brep, T_true, seed).cloud;
  }

  SceneTracker trackerAfterFirstView() {
    SceneTracker tracker(config_);
    tracker.integrate(capture(T_first_, 1), T_first_);
    return tracker;
  }

  const brep::ObjectDatabase db_ = sim::builtinObjects();
  sim::SceneState state_;
  std::unique_ptr<sim::SimulatedN10> n10_;
  TrackerConfig config_;
  const Eigen::Isometry3d T_first_ = sensor::lookAt({0.05, -0.55, 0.55}, {0.0, 0.0, 0.0});
  const Eigen::Isometry3d T_second_ = sensor::lookAt({-0.35, -0.40, 0.60}, {0.0, 0.02, 0.0});
};

// The cloud a view's B-Rep came from is read per pixel of the sensor's camera; one of another size
// cannot be, and the view is refused with the sizes named, the world as it was.
TEST_F(RegistrationTest, ACloudOfAnotherSizeThanTheCameraIsRefusedAndTheWorldIsUntouched) {
  SceneTracker tracker = trackerAfterFirstView();
  const std::string before = brep::toJson(tracker.world());
  recon::OrganizedCloud cloud = capture(T_second_, 2);
  const brep::BRep current = recon::reconstruct(cloud, config_.reconstruction, std::nullopt, T_second_).brep;
  cloud.height -= 1;
  cloud.points.resize(static_cast<std::size_t>(cloud.width) * static_cast<std::size_t>(cloud.height));
  try {
    tracker.integrate(current, cloud, T_second_);
    FAIL() << "a cloud of another size was read";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    EXPECT_NE(std::string(e.what()).find("752 x 479"), std::string::npos) << e.what();
  }
  EXPECT_EQ(brep::toJson(tracker.world()), before);
  EXPECT_EQ(tracker.views(), 1u);
}

TEST_F(RegistrationTest, APoseOff5mmAndHalfADegreeIsBroughtBackWithin05mmAnd005Degrees) {
  const recon::OrganizedCloud cloud = capture(T_second_, 2);
  const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> cases = {
      {{1, 0, 0}, {0, 1, 0}}, {{0, 1, 1}, {1, 0, 0}}, {{1, 1, 0}, {0, 0, 1}}, {{-1, 0, 1}, {1, -1, 1}}};
  for (const auto& [axis, dir] : cases) {
    const Eigen::Isometry3d T_reported = offsetPose(T_second_, axis, 0.5, dir, 0.005);
    SceneTracker t = trackerAfterFirstView();
    const ViewReport r = t.integrate(cloud, T_reported);
    ASSERT_TRUE(r.registration.used);
    ASSERT_FALSE(r.registration.refused) << *r.registration.refused;
    const PoseError before = poseError(T_second_, T_reported), after = poseError(T_second_, r.registration.T_world_cam);
    fmt::print(
        "perturbation axis ({:.0f} {:.0f} {:.0f}) dir ({:.0f} {:.0f} {:.0f}): {:.2f} mm / {:.3f}° -> {:.3f} mm / "
        "{:.4f}°, "
        "σ {:.3f} mm, {} of {} faces matched, {} axes, {} iterations, {:.2f} ms\n",
        axis.x(), axis.y(), axis.z(), dir.x(), dir.y(), dir.z(), before.translation_mm, before.rotation_deg,
        after.translation_mm, after.rotation_deg, r.registration.sigma.tail<3>().norm() * 1e3,
        r.registration.matched_faces, r.registration.current_faces, r.registration.constrained_axes,
        r.registration.iterations, r.registration.ms);
    EXPECT_LE(after.translation_mm, 0.5);
    EXPECT_LE(after.rotation_deg, 0.05);
    EXPECT_EQ(r.registration.constrained_axes, 6);
    // Nothing changed in the scene: at the corrected pose nothing may be removed.
    EXPECT_TRUE(r.changes.removed.empty()) << r.changes.removed.size() << " faces removed";
    EXPECT_TRUE(t.world().validate().empty());
  }
}

TEST_F(RegistrationTest, WithoutRegistrationThePoseErrorRemovesFacesThatAreThere) {
  // What the step is for: the same view at the same reported pose, integrated as the paper does.
  config_.registration.enabled = false;
  SceneTracker tracker = trackerAfterFirstView();
  // (5 mm / 0.5° removed faces here before the seen-through margin: a surface must lie beyond
  // 1.5 δ behind a face; 10 mm / 1° still does.)
  const ViewReport r =
      tracker.integrate(capture(T_second_, 2), offsetPose(T_second_, {1, 1, 0}, 1.0, {0, 0, 1}, 0.010));
  EXPECT_FALSE(r.registration.used);
  EXPECT_FALSE(r.changes.removed.empty())
      << "a 10 mm / 1° pose error no longer removes anything: this test shows nothing";
}

TEST_F(RegistrationTest, ACorrectionBeyondTheBoundIsRefusedAndLeavesTheWorldBitIdentical) {
  SceneTracker tracker = trackerAfterFirstView();
  const std::string world_before = brep::toJson(tracker.world());
  const std::uint32_t views_before = tracker.views();
  const recon::OrganizedCloud cloud = capture(T_second_, 2);
  for (const auto& [rot_deg, trans_m] : {std::pair{3.0, 0.05}, std::pair{0.3, 0.04}, std::pair{5.0, 0.08}}) {
    const Eigen::Isometry3d T_reported = offsetPose(T_second_, {1, 2, 0}, rot_deg, {1, 0, 1}, trans_m);
    try {
      tracker.integrate(cloud, T_reported);
      ADD_FAILURE() << "a view off by " << trans_m * 1e3 << " mm / " << rot_deg << "° was integrated";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kRefused) << e.what();
      EXPECT_NE(std::string(e.what()).find("registration refused"), std::string::npos) << e.what();
      fmt::print("{:.0f} mm / {:.1f}°: {}\n", trans_m * 1e3, rot_deg, e.what());
    }
    EXPECT_EQ(brep::toJson(tracker.world()), world_before);
    EXPECT_EQ(tracker.views(), views_before);
  }
  // The same view within the bound goes through afterwards: the refusals left no state behind.
  EXPECT_NO_THROW(tracker.integrate(cloud, offsetPose(T_second_, {1, 2, 0}, 0.5, {1, 0, 1}, 0.005)));
}

TEST_F(RegistrationTest, AnObjectThatMovedDoesNotPullTheViewOntoIt) {
  // Two objects moved by 3 cm and 1.5 cm and turned; the camera is where it says, then 5 mm / 0.5° off.
  state_.objects[1].pose = {0.13, 0.12, -0.3};
  state_.objects[4].pose = {0.22, -0.045, 0.95};
  const recon::OrganizedCloud cloud = capture(T_second_, 3);
  for (const Eigen::Isometry3d& T_reported : {T_second_, offsetPose(T_second_, {0, 1, 1}, 0.5, {1, 1, 0}, 0.005)}) {
    SceneTracker t = trackerAfterFirstView();
    const ViewReport r = t.integrate(cloud, T_reported);
    ASSERT_FALSE(r.registration.refused) << *r.registration.refused;
    const PoseError after = poseError(T_second_, r.registration.T_world_cam);
    fmt::print(
        "moved objects, reported {:.1f} mm off: corrected to {:.3f} mm / {:.4f}° of the truth, {} of {} faces "
        "matched\n",
        poseError(T_second_, T_reported).translation_mm, after.translation_mm, after.rotation_deg,
        r.registration.matched_faces, r.registration.current_faces);
    EXPECT_LE(after.translation_mm, 0.5);
    EXPECT_LE(after.rotation_deg, 0.05);
  }
}

TEST(Registration, ViewOfTheTableAloneKeepsTheDirectionsItCannotSee) {
  // A plane fixes its height and tilt; along it and about its normal the reported pose stands.
  brep::FaceInput table = sim::tableFace({});
  const brep::BRep world = brep::BRep::build({table});
  const Eigen::Isometry3d T = sensor::lookAt({0.0, -0.4, 0.6}, {0.0, 0.0, 0.0});
  brep::FaceInput patch;
  for (const auto& q : std::vector<Eigen::Vector2d>{{-0.2, -0.15}, {0.2, -0.15}, {0.2, 0.15}, {-0.2, 0.15}}) {
    patch.outer.emplace_back(q.x(), q.y(), 0.003);  // 3 mm high: the reported pose is 3 mm off in height
  }
  const brep::BRep current = brep::BRep::build({patch});
  const registration::RegistrationResult r = registration::registerView(world, current, T, {});
  ASSERT_FALSE(r.refused);
  const Eigen::Vector3d moved = r.correction * Eigen::Vector3d(0.05, 0.05, 0.003);
  EXPECT_NEAR(moved.z(), 0.0, 2e-4) << "the height is fixed by the table";
  EXPECT_NEAR(moved.x(), 0.05, 5e-4) << "along the table nothing says the pose is off";
  EXPECT_NEAR(moved.y(), 0.05, 5e-4);
  EXPECT_EQ(r.constrained_axes, 3);
  // The uncertainty of what the table cannot tell is the prior's.
  EXPECT_GT(r.sigma.tail<3>().maxCoeff(), 0.5 * registration::RegistrationParams{}.prior_translation_m);
}

TEST(Registration, ParamsAreCheckedAndReadFromJson) {
  registration::RegistrationParams p;
  p.max_translation_m = -1;
  EXPECT_THROW(p.check(), Error);
  const auto q = registration::paramsFromJson(nlohmann::json::parse(R"({"max_translation_m": 0.01, "enabled": false})"),
                                              "registration parameters");
  EXPECT_DOUBLE_EQ(q.max_translation_m, 0.01);
  EXPECT_FALSE(q.enabled);
  try {
    registration::paramsFromJson(nlohmann::json::parse(R"({"max_rotation": 1})"), "registration parameters");
    ADD_FAILURE() << "an unknown key was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("max_rotation"), std::string::npos) << e.what();
  }
  EXPECT_THROW(
      registration::paramsFromJson(nlohmann::json::parse(R"({"inlier_angle_deg": 95})"), "registration parameters"),
      Error);
  const auto back = registration::paramsFromJson(registration::paramsToJson(q), "registration parameters");
  EXPECT_DOUBLE_EQ(back.max_translation_m, 0.01);
}

}  // namespace
}  // namespace facet
