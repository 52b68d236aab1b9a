// A simulation that does not flatter us: the pose the robot reports is not where the
// camera is (pose_error.hpp), and the simulated N10 decides what it measures with its own model,
// which φ predicts only approximately (sensor.hpp, Measurability::kIndependent).
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "facet/calib/hand_eye.hpp"
#include "facet/core/error.hpp"
#include "facet/sim/pose_error.hpp"
#include "facet/sim/run.hpp"
#include "test_util.hpp"

namespace facet::sim {
namespace {

const std::filesystem::path kSource = FACET_SOURCE_DIR;

// 200 joint sets drawn uniformly inside 90 % of the limits: any of them the arm can take.
std::vector<Eigen::VectorXd> randomJoints(const robot::RobotModel& robot, std::uint64_t seed, int count = 200) {
  std::mt19937_64 rng(seed);
  std::vector<Eigen::VectorXd> out;
  for (int n = 0; n < count; ++n) {
    Eigen::VectorXd q(static_cast<Eigen::Index>(robot.joints.size()));
    for (std::size_t k = 0; k < robot.joints.size(); ++k) {
      const auto& j = robot.joints[k];
      q(static_cast<Eigen::Index>(k)) =
          std::uniform_real_distribution<double>(0.9 * j.q_min_rad, 0.9 * j.q_max_rad)(rng);
    }
    out.push_back(q);
  }
  return out;
}

PoseErrorSummary errorOver(const PoseErrorModel& model, const RobotSetup& robot,
                           const std::vector<Eigen::VectorXd>& joints) {
  PoseErrorSummary s;
  s.level = poseErrorLevelName(model.params().level);
  for (std::size_t k = 0; k < joints.size(); ++k) {
    const auto p = model.poses(robot.T_world_base, joints[k], 100 + k);
    s.reported.add(p.T_world_cam_true, p.T_world_cam_reported);
  }
  return s;
}

TEST(SimPoseError, ReportedPoseIsAFewMillimetresOffAtLevelRobotExactAtNoneAndReproducible) {
  const RobotSetup robot = loadRobotSetup(kSource / "calib");
  const auto joints = randomJoints(robot.robot, 11);

  const PoseErrorModel none(robot.robot, robot.T_flange_cam, PoseErrorParams::none(), 7);
  EXPECT_TRUE(PoseErrorParams::none().exact());
  EXPECT_FALSE(none.handEye().has_value());
  for (std::size_t k = 0; k < joints.size(); ++k) {
    const auto p = none.poses(robot.T_world_base, joints[k], k);
    const Eigen::Isometry3d fk =
        robot.T_world_base * robot::forwardKinematics(robot.robot, joints[k]) * robot.T_flange_cam;
    ASSERT_EQ(p.T_world_cam_true.matrix(), fk.matrix()) << k;
    ASSERT_EQ(p.T_world_cam_reported.matrix(), p.T_world_cam_true.matrix())
        << "level none reports the true pose, view " << k;
  }

  const PoseErrorModel model(robot.robot, robot.T_flange_cam, PoseErrorParams::robot(), 7);
  const PoseErrorSummary e = errorOver(model, robot, joints);
  std::printf("  level robot over %zu joint sets: %s\n", joints.size(), describePoseError(e).c_str());
  // σ 0.5 mm on 14 lengths, 0.05° on 14 angles over a ~1 m arm, 0.02° per encoder, part of it
  // absorbed by the calibrated X: a few millimetres, not tenths and not centimetres.
  EXPECT_GT(e.reported.meanTranslation_mm(), 0.5);
  EXPECT_LT(e.reported.meanTranslation_mm(), 6.0);
  EXPECT_LT(e.reported.translation_max_mm, 15.0);
  EXPECT_GT(e.reported.meanRotation_deg(), 0.02);
  EXPECT_LT(e.reported.meanRotation_deg(), 0.5);
  // The true pose is what the calibration files say; only the report moves.
  const auto p0 = model.poses(robot.T_world_base, joints[0], 100);
  EXPECT_EQ(p0.T_world_cam_true.matrix(), none.poses(robot.T_world_base, joints[0], 100).T_world_cam_true.matrix());
  EXPECT_GT((p0.q_reported_rad - joints[0]).norm(), 0.0) << "the encoders read with noise";

  // Reproducible with the seed; another seed is another robot.
  const PoseErrorModel again(robot.robot, robot.T_flange_cam, PoseErrorParams::robot(), 7);
  const PoseErrorModel other(robot.robot, robot.T_flange_cam, PoseErrorParams::robot(), 8);
  for (std::size_t k = 0; k < 20; ++k) {
    const auto a = model.poses(robot.T_world_base, joints[k], 100 + k),
               b = again.poses(robot.T_world_base, joints[k], 100 + k);
    ASSERT_EQ(a.T_world_cam_reported.matrix(), b.T_world_cam_reported.matrix()) << k;
  }
  EXPECT_GT(calib::translationErrorMm(model.poses(robot.T_world_base, joints[0], 100).T_world_cam_reported,
                                      other.poses(robot.T_world_base, joints[0], 100).T_world_cam_reported),
            0.01);

  // The scale factor scales the errors (0: nothing but the calibration's dot noise, which is off too).
  PoseErrorParams twice = PoseErrorParams::robot();
  twice.scale = 2.0;
  const PoseErrorSummary e2 = errorOver(PoseErrorModel(robot.robot, robot.T_flange_cam, twice, 7), robot, joints);
  EXPECT_GT(e2.reported.meanTranslation_mm(), 1.5 * e.reported.meanTranslation_mm());
  PoseErrorParams zero = PoseErrorParams::robot();
  zero.scale = 0.0;
  zero.calibrate_hand_eye = false;
  EXPECT_TRUE(zero.exact());
  EXPECT_EQ(
      errorOver(PoseErrorModel(robot.robot, robot.T_flange_cam, zero, 7), robot, joints).reported.translation_max_mm,
      0.0);
}

TEST(SimPoseError, HandEyeXComesFromACalibrationOnSimulatedDots) {
  const RobotSetup robot = loadRobotSetup(kSource / "calib");
  const PoseErrorModel model(robot.robot, robot.T_flange_cam, PoseErrorParams::robot(), 3);
  ASSERT_TRUE(model.handEye().has_value()) << "level robot calibrates X";
  const calib::HandEyeResult& he = *model.handEye();
  EXPECT_EQ(he.num_views, PoseErrorParams::robot().hand_eye_views);
  EXPECT_EQ(model.reportedFlangeCam().matrix(), he.T_flange_cam.matrix())
      << "the reported pose goes through the calibrated X";
  const double t_mm = calib::translationErrorMm(he.T_flange_cam, robot.T_flange_cam);
  const double r_deg = calib::rotationErrorDeg(he.T_flange_cam, robot.T_flange_cam);
  std::printf("  calibrated X vs true: %.3f mm %.4f deg, rms %.3f px over %d views\n", t_mm, r_deg, he.rms_px,
              he.num_views);
  EXPECT_GT(t_mm, 0.01) << "a calibration through a perturbed robot cannot find X exactly";
  EXPECT_LT(t_mm, 5.0);
  EXPECT_GT(r_deg, 1e-4);
  EXPECT_LT(r_deg, 0.5);
  // The perturbed robot's flange poses make the dots fit worse than the 0.2 px dot noise alone would.
  EXPECT_GT(he.rms_px, 0.15);
  EXPECT_NE(model.reportedRobot().joints[1].d_m, robot.robot.joints[1].d_m) << "the DH table is perturbed";
  // Without the calibration the true X is used.
  PoseErrorParams no_cal = PoseErrorParams::robot();
  no_cal.calibrate_hand_eye = false;
  const PoseErrorModel plain(robot.robot, robot.T_flange_cam, no_cal, 3);
  EXPECT_FALSE(plain.handEye().has_value());
  EXPECT_EQ(plain.reportedFlangeCam().matrix(), robot.T_flange_cam.matrix());
}

std::string scenarioWith(const std::string& pose_error) {
  return fmt::format(R"({{"name": "p", "objects": [], "pose_error": {},
                          "views": [{{"eye": [0.0, -0.30, 0.45], "target": [0.0, 0.15, 0.0]}}]}})",
                     pose_error);
}

TEST(SimPoseError, ScenarioPoseErrorBlocksParseAndBadOnesNameTheField) {
  EXPECT_FALSE(
      parseScenario(R"({"name": "p", "objects": [], "views": [{"q_deg": [0, 30, 0, -80, 0, 60, 0]}]})", "s.json")
          .pose_error);
  const Scenario robot = parseScenario(scenarioWith(R"("robot")"), "s.json");
  ASSERT_TRUE(robot.pose_error);
  EXPECT_EQ(robot.pose_error->level, PoseErrorLevel::kRobot);
  EXPECT_DOUBLE_EQ(robot.pose_error->joint_sigma_deg, 0.02);
  EXPECT_TRUE(robot.pose_error->calibrate_hand_eye);
  const Scenario none = parseScenario(scenarioWith(R"("none")"), "s.json");
  ASSERT_TRUE(none.pose_error);
  EXPECT_TRUE(none.pose_error->exact());

  // An object tunes the robot level unless it names another.
  const Scenario tuned =
      parseScenario(scenarioWith(R"({"scale": 2.5, "joint_sigma_deg": 0.05, "hand_eye_views": 12})"), "s.json");
  ASSERT_TRUE(tuned.pose_error);
  EXPECT_EQ(tuned.pose_error->level, PoseErrorLevel::kRobot);
  EXPECT_DOUBLE_EQ(tuned.pose_error->scale, 2.5);
  EXPECT_DOUBLE_EQ(tuned.pose_error->joint_sigma_deg, 0.05);
  EXPECT_DOUBLE_EQ(tuned.pose_error->dh_length_sigma_m, 0.0005);
  EXPECT_EQ(tuned.pose_error->hand_eye_views, 12);
  const Scenario from_none = parseScenario(scenarioWith(R"({"level": "none", "dh_angle_sigma_deg": 0.1})"), "s.json");
  EXPECT_EQ(from_none.pose_error->level, PoseErrorLevel::kNone);
  EXPECT_DOUBLE_EQ(from_none.pose_error->dh_angle_sigma_deg, 0.1);
  EXPECT_FALSE(from_none.pose_error->calibrate_hand_eye);
  // The block round-trips through the file format.
  const Scenario back = parseScenario(toJson(tuned), "back.json");
  ASSERT_TRUE(back.pose_error);
  EXPECT_DOUBLE_EQ(back.pose_error->scale, 2.5);
  EXPECT_EQ(back.pose_error->hand_eye_views, 12);
  EXPECT_EQ(back.pose_error->calibrate_hand_eye, tuned.pose_error->calibrate_hand_eye);

  using facet::testing::errorOf;
  const auto bad = [](const std::string& block) {
    return errorOf([&] { parseScenario(scenarioWith(block), "s.json"); });
  };
  for (const auto& [block, field] :
       std::vector<std::pair<std::string, std::string>>{{R"("wobbly")", "'wobbly'"},
                                                        {R"(5)", "pose_error"},
                                                        {R"({"scale": -1})", "scale"},
                                                        {R"({"joint_sigma_deg": "much"})", "joint_sigma_deg"},
                                                        {R"({"dh_length_sigma_m": -0.001})", "dh_length_sigma_m"},
                                                        {R"({"hand_eye_views": 2})", "hand_eye_views"},
                                                        {R"({"calibrate_hand_eye": 1})", "calibrate_hand_eye"},
                                                        {R"({"level": "loose"})", "'loose'"},
                                                        {R"({"jitter_deg": 0.1})", "jitter_deg"}}) {
    const std::string e = bad(block);
    EXPECT_NE(e.find("s.json: pose_error"), std::string::npos) << block << ": " << e;
    EXPECT_NE(e.find(field), std::string::npos) << block << " should name " << field << ": " << e;
  }
}

// φ under the sensor's limits (the classifier's prediction) against what the independent sensor
// measured, with the noise that is not about measurability (speckles, dropouts, borders) off.
struct Disagreement {
  std::size_t phi_yes_measured = 0, phi_yes_missing = 0, phi_no_measured = 0;
  std::size_t grazing_measured = 0, range_measured = 0, shadow = 0, shadow_measured = 0;
};

Disagreement disagreement(const Capture& cap, const scene::Projection& phi) {
  Disagreement d;
  for (std::size_t k = 0; k < phi.face_id.size(); ++k) {
    if (phi.face_id[k] == brep::kNoFace) continue;
    const bool measured = recon::OrganizedCloud::valid(cap.cloud.points[k]);
    if (phi.measurable(k)) {
      ++(measured ? d.phi_yes_measured : d.phi_yes_missing);
      continue;
    }
    d.phi_no_measured += measured ? 1 : 0;
    if (measured && (phi.flags[k] & scene::kGrazing)) ++d.grazing_measured;
    if (measured && (phi.flags[k] & scene::kOutOfRange)) ++d.range_measured;
    if (phi.flags[k] & scene::kStereoShadow) {
      ++d.shadow;
      d.shadow_measured += measured ? 1 : 0;
    }
  }
  return d;
}

TEST(SimSensorIndependent, PhiIsWrongBothWaysOnSomePixels) {
  SimSensorConfig own = loadSimSensorConfig(kSource / "calib" / "sim_n10_independent.json");
  EXPECT_EQ(own.name, "n10_independent");
  ASSERT_EQ(own.params.measurability, Measurability::kIndependent);
  EXPECT_EQ(loadRunParams(kSource / "calib", "n10_independent").sensor.params.measurability,
            Measurability::kIndependent);
  EXPECT_EQ(loadSimSensorConfig(kSource / "calib" / "sim_n10.json").params.measurability, Measurability::kPhi);
  for (SimSensorConfig* c : {&own}) {
    c->params.speckle_fraction = 0;
    c->params.dropout_blobs = 0;
    c->params.border_px = 0;
  }
  SimSensorConfig phi_cfg = own;
  phi_cfg.params.measurability = Measurability::kPhi;
  SimulatedN10 cam_own(own), cam_phi(phi_cfg);

  const auto db = builtinObjects();
  SceneState state;
  state.objects = {{"a", "box_tall", {0.0, 0.1, 0.0}, 0}};
  const TruthScene truth = buildTruth(state, db);
  sensor::SensorLimits limits = own.sensor.limits;  // what the tracker's classifier assumes
  limits.min_face_pixels = 0;

  // A low view: the far table at 35°–78° incidence, the box casting a stereo shadow.
  const Eigen::Isometry3d T_low = lookAt({0.0, -0.40, 0.40}, {0.0, 0.20, 0.0});
  const scene::Projection phi_low = cam_own.render(truth.brep, T_low, limits);
  const Disagreement low = disagreement(cam_own.capture(truth.brep, T_low, 3), phi_low);
  // Straight down from just below the near limit: φ calls the whole table out of range.
  const Eigen::Isometry3d T_close = lookAt({0.3, -0.2, 0.29}, {0.3, -0.19, 0.0});
  const scene::Projection phi_close = cam_own.render(truth.brep, T_close, limits);
  const Disagreement close = disagreement(cam_own.capture(truth.brep, T_close, 3), phi_close);
  std::printf(
      "  low view: phi measurable %zu (sensor measured %zu, missing %zu), phi not measurable but measured %zu "
      "(grazing %zu), stereo shadow %zu (measured %zu); close view: out of range but measured %zu\n",
      low.phi_yes_measured + low.phi_yes_missing, low.phi_yes_measured, low.phi_yes_missing, low.phi_no_measured,
      low.grazing_measured, low.shadow, low.shadow_measured, close.range_measured);

  EXPECT_GT(low.phi_yes_missing, 500u)
      << "phi says measurable where the sensor measured nothing (holes from 50 deg on)";
  EXPECT_GT(low.grazing_measured, 500u) << "phi says grazing where the sensor measured (60-70 deg)";
  EXPECT_GT(close.range_measured, 1000u) << "phi says out of range where the sensor's own near limit let it measure";
  // The model is the sensor's own, not noise: most of what φ predicts holds, its shadows included.
  EXPECT_GT(low.phi_yes_measured, 4 * low.phi_yes_missing);
  ASSERT_GT(low.shadow, 500u);
  EXPECT_LT(low.shadow_measured, low.shadow / 20) << "the sensor's own stereo test finds the box's shadow too";

  // The φ-driven sensor, same noise settings: φ is never wrong the second way (the test's contrast).
  const Disagreement phi = disagreement(cam_phi.capture(truth.brep, T_low, 3), phi_low);
  EXPECT_EQ(phi.phi_no_measured, 0u);
  EXPECT_EQ(disagreement(cam_phi.capture(truth.brep, T_close, 3), phi_close).phi_no_measured, 0u);
}

TEST(SimSensorIndependent, FileErrorsNameTheField) {
  const auto dir = std::filesystem::temp_directory_path() / "facet_test_sim_pose";
  std::filesystem::create_directories(dir);
  const auto write = [&](const std::string& body) {
    const auto path = dir / "sim_bad.json";
    std::ofstream(path) << body;
    return facet::testing::errorOf([&] { loadSimSensorConfig(path); });
  };
  EXPECT_NE(write(R"({"measurability": "psychic"})").find("'measurability' 'psychic'"), std::string::npos);
  EXPECT_NE(write(R"({"measurability": "independent", "independent": {"stereo_tol": 1}})")
                .find("independent: unknown key 'stereo_tol'"),
            std::string::npos);
  EXPECT_NE(write(R"({"independent": {"incidence_full_deg": 75}})").find("independent.incidence_full_deg"),
            std::string::npos);
  EXPECT_NE(write(R"({"independent": {"range_sigma_m": -1}})").find("independent.range_sigma_m"), std::string::npos);
  EXPECT_NE(
      write(R"({"measurability": "independent", "noise": {"incidence_ramp_deg": 10}})").find("incidence_ramp_deg"),
      std::string::npos);
  EXPECT_EQ(write(R"({"measurability": "independent"})"), "");
  std::filesystem::remove_all(dir);
}

// The hard setting end to end: the robot's pose error and the independent sensor. The world must be
// valid after every view (prefixes of the scenario: each view's seeds depend on its index only, so
// a prefix run is the full run's beginning); the sensor captures at the true pose, so its cloud is
// the one a run without pose error gets.
TEST(SimPoseError, RobotLevelRunKeepsTheWorldValidAfterEveryView) {
  const auto db = loadDatabase(kSource / "data");
  const Scenario full = loadScenario(kSource / "data" / "scenarios" / "removed.json");
  RunParams params = loadRunParams(kSource / "calib", "n10_independent");
  params.recognizer = RecognizerKind::kOracle;
  params.pose_error = PoseErrorParams::robot();
  Runner runner(params, db);
  ScenarioResult last;
  std::size_t failures = 0;
  for (std::size_t n = 1; n <= full.views.size(); ++n) {
    Scenario s = full;
    s.views.resize(n);
    last = runner.run(s);
    ASSERT_EQ(last.views.size(), n);
    const auto problems = last.world.validate();
    EXPECT_TRUE(problems.empty()) << "world invalid after view " << n - 1 << ": "
                                  << (problems.empty() ? std::string() : problems.front().message);
    for (const auto& f : last.views.back().failures)
      std::printf("  view %zu (%s): %s\n", n - 1, last.views.back().label.c_str(), f.c_str());
    failures += last.views.back().failures.size();
  }
  EXPECT_EQ(failures, 0u) << "views whose expectations failed under the robot's pose error (printed above)";
  std::printf("  %s\n", describePoseError(last.pose_error).c_str());
  EXPECT_EQ(last.pose_error.level, "robot");
  EXPECT_EQ(last.pose_error.reported.views, full.views.size());
  EXPECT_EQ(last.pose_error.runs, 1u);
  EXPECT_GT(last.pose_error.reported.meanTranslation_mm(), 0.1);
  EXPECT_GT(last.pose_error.hand_eye_translation_sum_mm, 0.0);
  for (const auto& v : last.views)
    EXPECT_GT(calib::translationErrorMm(v.T_world_cam, v.T_world_cam_true), 0.0) << v.label;
  EXPECT_NE(last.toJson().dump().find("\"T_world_cam_true\""), std::string::npos);

  // A scenario's block overrides the run's level; the capture is the same (true pose, same seed).
  Scenario exact = full;
  exact.pose_error = PoseErrorParams::none();
  const ScenarioResult r_none = runner.run(exact);
  ASSERT_EQ(r_none.views.size(), last.views.size());
  EXPECT_EQ(r_none.pose_error.reported.translation_max_mm, 0.0);
  for (std::size_t k = 0; k < last.views.size(); ++k) {
    EXPECT_EQ(r_none.views[k].cloud_points, last.views[k].cloud_points)
        << "view " << k << ": the sensor captures at the true pose";
    EXPECT_EQ(r_none.views[k].T_world_cam_true.matrix(), last.views[k].T_world_cam_true.matrix()) << k;
    EXPECT_EQ(r_none.views[k].T_world_cam.matrix(), r_none.views[k].T_world_cam_true.matrix()) << k;
  }
}

}  // namespace
}  // namespace facet::sim
