// Hand-eye calibration: LWR 4 kinematics, plate pose, Park–Martin, Ceres refinement, covariance,
// JSON files and every bad input the issue lists. Synthetic data with known ground truth.
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <Eigen/Core>
#include <opencv2/core/eigen.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "test_util.hpp"
#include "facet/calib/hand_eye.hpp"
#include "facet/calib/hand_eye_io.hpp"
#include "facet/calib/hand_eye_sim.hpp"
#include "facet/robot/kinematics.hpp"
#include "facet/core/error.hpp"
#include "facet/sensor/camera.hpp"

using namespace facet::calib;
using namespace facet::robot;

namespace {

constexpr double kPi = std::numbers::pi;

Eigen::Matrix3d rotY(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(); }
Eigen::Matrix3d rotZ(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }

Eigen::VectorXd single(int joint, double angle) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  q[joint] = angle;
  return q;
}

using facet::testing::errorOf;

std::string tempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("facet_test_calib_" + name)).string();
}

struct NamedX {
  std::string method;
  Eigen::Isometry3d T_flange_cam;
};

// OpenCV's own Eigen bridge (opencv2/core/eigen.hpp).
template <typename Matrix>
cv::Mat toCv(const Matrix& m) {
  cv::Mat out;
  cv::eigen2cv(m, out);
  return out;
}

// Every closed form we can run, on the per-view plate poses calibrateHandEye starts from (left camera):
// our Park–Martin, and OpenCV's five calibrateHandEye methods.
std::vector<NamedX> closedForms(const HandEyeObservations& obs) {
  const std::vector<Eigen::Vector3d> p_plate = plateDots(obs.plate);
  std::vector<Eigen::Isometry3d> F, C;
  std::vector<cv::Mat> R_gripper2base, t_gripper2base, R_target2cam, t_target2cam;
  for (const HandEyeView& v : obs.views) {
    F.push_back(forwardKinematics(obs.robot, v.q_rad));
    C.push_back(estimatePlatePose(obs.camera.left, p_plate, v.dots_left_px));
    R_gripper2base.push_back(toCv(Eigen::Matrix3d(F.back().linear())));
    t_gripper2base.push_back(toCv(Eigen::Vector3d(F.back().translation())));
    R_target2cam.push_back(toCv(Eigen::Matrix3d(C.back().linear())));
    t_target2cam.push_back(toCv(Eigen::Vector3d(C.back().translation())));
  }
  std::vector<NamedX> out = {{"facet park-martin", solveAxXbParkMartin(F, C)}};
  const std::pair<const char*, cv::HandEyeCalibrationMethod> methods[] = {
      {"opencv tsai", cv::CALIB_HAND_EYE_TSAI},
      {"opencv park", cv::CALIB_HAND_EYE_PARK},
      {"opencv horaud", cv::CALIB_HAND_EYE_HORAUD},
      {"opencv andreff", cv::CALIB_HAND_EYE_ANDREFF},
      {"opencv daniilidis", cv::CALIB_HAND_EYE_DANIILIDIS}};
  for (const auto& [name, method] : methods) {
    cv::Mat R, t;
    cv::calibrateHandEye(R_gripper2base, t_gripper2base, R_target2cam, t_target2cam, R, t, method);
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) X.linear()(r, c) = R.at<double>(r, c);
      X.translation()[r] = t.at<double>(r, 0);
    }
    out.push_back({name, X});
  }
  return out;
}

}  // namespace

// ---------------------------------------------------------------- kinematics

TEST(Kinematics, ZeroPoseIsStraightUp) {
  const Eigen::Isometry3d T = forwardKinematics(lwr4Nominal(), Eigen::VectorXd::Zero(7));
  EXPECT_TRUE(T.linear().isApprox(Eigen::Matrix3d::Identity(), 1e-12));
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(0, 0, 0.3105 + 0.40 + 0.39 + 0.078), 1e-12));
}

TEST(Kinematics, SingleJointRotationsMatchHandComputedPoses) {
  const RobotModel robot = lwr4Nominal();
  const double t = 0.5;
  // Joint 1 turns the straight arm about the base z axis.
  Eigen::Isometry3d T = forwardKinematics(robot, single(0, t));
  EXPECT_TRUE(T.linear().isApprox(rotZ(t), 1e-12));
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(0, 0, 1.1785), 1e-12));
  // Joint 2: axis z1 = −y_base through (0, 0, 0.3105); 0.868 m of arm above it.
  T = forwardKinematics(robot, single(1, t));
  EXPECT_TRUE(T.linear().isApprox(rotY(-t), 1e-12));
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(-0.868 * std::sin(t), 0, 0.3105 + 0.868 * std::cos(t)), 1e-12));
  // Joint 4: axis z3 = +y_base through (0, 0, 0.7105); 0.468 m above it.
  T = forwardKinematics(robot, single(3, t));
  EXPECT_TRUE(T.linear().isApprox(rotY(t), 1e-12));
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(0.468 * std::sin(t), 0, 0.7105 + 0.468 * std::cos(t)), 1e-12));
  // Joint 6: axis z5 = −y_base through (0, 0, 1.1005); 0.078 m above it.
  T = forwardKinematics(robot, single(5, t));
  EXPECT_TRUE(T.linear().isApprox(rotY(-t), 1e-12));
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(-0.078 * std::sin(t), 0, 1.1005 + 0.078 * std::cos(t)), 1e-12));
  // Joint 7 spins the flange about its own axis.
  T = forwardKinematics(robot, single(6, t));
  EXPECT_TRUE(T.linear().isApprox(rotZ(t), 1e-12));
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(0, 0, 1.1785), 1e-12));
}

TEST(Kinematics, JointLimits) {
  const RobotModel robot = lwr4Nominal();
  EXPECT_NEAR(robot.joints[0].q_max_rad, 170.0 * kPi / 180.0, 1e-12);
  EXPECT_NEAR(robot.joints[1].q_max_rad, 120.0 * kPi / 180.0, 1e-12);
  EXPECT_NO_THROW(checkJointLimits(robot, single(1, 2.0)));
  EXPECT_EQ(errorOf([&] { checkJointLimits(robot, single(1, 2.5), "view 4"); }),
            "view 4: joint 2 angle 2.500 rad outside limit ±2.094");
  EXPECT_NE(errorOf([&] { forwardKinematics(robot, Eigen::VectorXd::Zero(6)); }).find("6 joint angles"),
            std::string::npos);
}

TEST(Kinematics, FileMatchesNominalTable) {
  const RobotModel file = loadRobotModel(std::string(FACET_SOURCE_DIR) + "/calib/kuka_lwr4.json");
  const RobotModel nominal = lwr4Nominal();
  ASSERT_EQ(file.joints.size(), 7u);
  for (std::size_t i = 0; i < 7; ++i) {
    EXPECT_NEAR(file.joints[i].d_m, nominal.joints[i].d_m, 1e-12) << i;
    EXPECT_NEAR(file.joints[i].a_m, nominal.joints[i].a_m, 1e-12) << i;
    EXPECT_NEAR(file.joints[i].alpha_rad, nominal.joints[i].alpha_rad, 1e-12) << i;
    EXPECT_NEAR(file.joints[i].q_max_rad, nominal.joints[i].q_max_rad, 1e-9) << i;
    EXPECT_NEAR(file.joints[i].q_min_rad, nominal.joints[i].q_min_rad, 1e-9) << i;
  }
}

// ---------------------------------------------------------------- plate pose and closed form

TEST(PlatePose, ExactFromNoiseFreeDots) {
  const facet::sensor::PinholeCamera cam = facet::sensor::nominalEnsensoN10().camera.left;
  const std::vector<Eigen::Vector3d> p = plateDots(DotPlate{});
  Eigen::Isometry3d T_cam_plate = Eigen::Isometry3d::Identity();
  T_cam_plate.linear() = (Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 0.5).normalized())).toRotationMatrix();
  T_cam_plate.translation() = Eigen::Vector3d(0.03, -0.02, 0.6);
  std::vector<Eigen::Vector2d> dots;
  for (const auto& pp : p) dots.push_back(*project(cam, T_cam_plate * pp));
  const Eigen::Isometry3d est = estimatePlatePose(cam, p, dots);
  EXPECT_LT(rotationErrorDeg(est, T_cam_plate), 1e-8);
  EXPECT_LT(translationErrorMm(est, T_cam_plate), 1e-8);
}

TEST(ClosedForm, ParkMartinExactWithoutNoise) {
  SimulationParams sp;
  sp.noise_px = 0.0;
  const HandEyeObservations obs = simulateObservations(sp);
  std::vector<Eigen::Isometry3d> F, C;
  for (const HandEyeView& v : obs.views) {
    F.push_back(forwardKinematics(obs.robot, v.q_rad));
    C.push_back(estimatePlatePose(obs.camera.left, plateDots(obs.plate), v.dots_left_px));
  }
  const Eigen::Isometry3d X = solveAxXbParkMartin(F, C);
  EXPECT_LT(rotationErrorDeg(X, obs.ground_truth->T_flange_cam), 1e-6);
  EXPECT_LT(translationErrorMm(X, obs.ground_truth->T_flange_cam), 1e-6);
}

// ---------------------------------------------------------------- accuracy (issue bounds)

TEST(HandEye, SimulatedViewsAreWithinLimitsAndInView) {
  SimulationParams sp;
  sp.num_views = 20;
  const HandEyeObservations obs = simulateObservations(sp);
  ASSERT_EQ(obs.views.size(), 20u);
  EXPECT_NO_THROW(validateObservations(obs));
  for (const HandEyeView& v : obs.views)
    for (const auto& d : v.dots_left_px) {
      EXPECT_GE(d.x(), 0.0);
      EXPECT_LE(d.x(), 751.0);
      EXPECT_GE(d.y(), 0.0);
      EXPECT_LE(d.y(), 479.0);
    }
}

TEST(HandEye, NoNoiseRecoversXExactly) {
  SimulationParams sp;
  sp.num_views = 20;
  sp.noise_px = 0.0;
  const HandEyeObservations obs = simulateObservations(sp);
  const HandEyeResult r = calibrateHandEye(obs);
  EXPECT_LT(rotationErrorDeg(r.T_flange_cam, obs.ground_truth->T_flange_cam), 1e-6);
  EXPECT_LT(translationErrorMm(r.T_flange_cam, obs.ground_truth->T_flange_cam), 1e-6);
  EXPECT_TRUE(r.outlier_views.empty());
  EXPECT_LT(r.rms_px, 1e-6);
}

TEST(HandEye, TwentyViewsAtPointTwoPixelNoise) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    SimulationParams sp;
    sp.num_views = 20;
    sp.noise_px = 0.2;
    sp.seed = seed;
    const HandEyeObservations obs = simulateObservations(sp);
    const HandEyeResult r = calibrateHandEye(obs);
    const double rot = rotationErrorDeg(r.T_flange_cam, obs.ground_truth->T_flange_cam);
    const double tr = translationErrorMm(r.T_flange_cam, obs.ground_truth->T_flange_cam);
    fmt::print(
        "seed {}: rotation error {:.5f}°, translation error {:.4f} mm, rms {:.3f} px, "
        "sigma {:.5f}° / {:.4f} mm, {:.1f} ms\n",
        seed, rot, tr, r.rms_px, r.sigma_rot_total_deg, r.sigma_trans_total_mm, r.solve_time_ms);
    // Measured (seeds 1, 2, 3): 0.0044°, 0.0073°, 0.0013° and 0.067, 0.053, 0.034 mm; bounds at about
    // twice the worst. Seeds 1–30 reach 0.0126° and 0.165 mm at worst.
    EXPECT_LE(rot, 0.015) << "seed " << seed;
    EXPECT_LE(tr, 0.13) << "seed " << seed;
    EXPECT_TRUE(r.outlier_views.empty()) << "seed " << seed;
    EXPECT_NEAR(r.rms_px, 0.2 * std::sqrt(2.0), 0.04) << "seed " << seed;  // 2-D distance RMS
    EXPECT_TRUE(r.covariance_valid);
  }
}

TEST(HandEye, StereoViewsUseBothCameras) {
  SimulationParams sp;
  sp.num_views = 20;
  sp.stereo = true;
  const HandEyeObservations obs = simulateObservations(sp);
  ASSERT_EQ(obs.views[0].dots_right_px.size(), obs.views[0].dots_left_px.size());
  const HandEyeResult r = calibrateHandEye(obs);
  // Measured (seed 1): 0.0026° and 0.034 mm, against 0.0044° and 0.067 mm with the left camera alone;
  // bounds at about twice that. Seeds 1–30 reach 0.0067° and 0.094 mm at worst.
  EXPECT_LE(rotationErrorDeg(r.T_flange_cam, obs.ground_truth->T_flange_cam), 0.005);
  EXPECT_LE(translationErrorMm(r.T_flange_cam, obs.ground_truth->T_flange_cam), 0.065);
}

TEST(HandEye, RefinementBeatsEveryClosedForm) {
  // The refinement weighs every dot; a closed form only sees per-view plate poses. On the same
  // observations (20 views, 0.2 px) it must beat the best of our Park–Martin and OpenCV's five methods
  // on each seed by 3× (measured on seeds 1–10: at least 6.5× in rotation, 6.4× in translation), and
  // over the ten seeds by 10× (measured: summed error 0.063× and 0.061× the best closed forms'; one
  // Levenberg–Marquardt step, max_iterations = 1, gets 0.103× and 0.1003× and fails here). Per seed
  // holds on these seeds, not as a law: of seeds 1–30, on seed 19 Daniilidis's rotation (0.0048°) was
  // nearer the truth than the refinement's (0.0054°); the sum is the general claim.
  double refined_rot = 0, refined_tr = 0, closed_rot = 0, closed_tr = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SimulationParams sp;
    sp.num_views = 20;
    sp.noise_px = 0.2;
    sp.seed = seed;
    const HandEyeObservations obs = simulateObservations(sp);
    const Eigen::Isometry3d& X = obs.ground_truth->T_flange_cam;
    const HandEyeResult r = calibrateHandEye(obs);
    const double rot = rotationErrorDeg(r.T_flange_cam, X), tr = translationErrorMm(r.T_flange_cam, X);
    std::string best_rot_method, best_tr_method;
    double best_rot = std::numeric_limits<double>::infinity(), best_tr = best_rot;
    for (const NamedX& c : closedForms(obs)) {
      if (rotationErrorDeg(c.T_flange_cam, X) < best_rot) {
        best_rot = rotationErrorDeg(c.T_flange_cam, X);
        best_rot_method = c.method;
      }
      if (translationErrorMm(c.T_flange_cam, X) < best_tr) {
        best_tr = translationErrorMm(c.T_flange_cam, X);
        best_tr_method = c.method;
      }
    }
    fmt::print("seed {}: refined {:.5f}°, {:.4f} mm; best closed form {:.5f}° ({}), {:.4f} mm ({})\n", seed, rot, tr,
               best_rot, best_rot_method, best_tr, best_tr_method);
    EXPECT_LT(3.0 * rot, best_rot) << "seed " << seed << ": refined " << rot << "°, " << best_rot_method << " "
                                   << best_rot << "°";
    EXPECT_LT(3.0 * tr, best_tr) << "seed " << seed << ": refined " << tr << " mm, " << best_tr_method << " " << best_tr
                                 << " mm";
    refined_rot += rot;
    refined_tr += tr;
    closed_rot += best_rot;
    closed_tr += best_tr;
  }
  fmt::print("mean over seeds 1-10: refined / best closed form {:.3f} (rotation), {:.3f} (translation)\n",
             refined_rot / closed_rot, refined_tr / closed_tr);
  EXPECT_LT(refined_rot, closed_rot / 10.0) << "summed rotation errors over seeds 1-10";
  EXPECT_LT(refined_tr, closed_tr / 10.0) << "summed translation errors over seeds 1-10";
}

TEST(HandEye, TenPercentCorruptedViewsAreFlaggedAndDoNotPullX) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    SimulationParams sp;
    sp.num_views = 20;
    sp.noise_px = 0.2;
    sp.outlier_fraction = 0.1;
    sp.outlier_shift_px = 30.0;
    sp.seed = seed;
    const HandEyeObservations obs = simulateObservations(sp);
    ASSERT_EQ(obs.ground_truth->corrupted_views.size(), 2u);
    const HandEyeResult r = calibrateHandEye(obs);
    const double rot = rotationErrorDeg(r.T_flange_cam, obs.ground_truth->T_flange_cam);
    const double tr = translationErrorMm(r.T_flange_cam, obs.ground_truth->T_flange_cam);
    fmt::print(
        "seed {} with outliers: rotation error {:.5f}°, translation error {:.4f} mm "
        "(closed form {:.3f}°, {:.2f} mm)\n",
        seed, rot, tr, rotationErrorDeg(r.T_flange_cam_closed_form, obs.ground_truth->T_flange_cam),
        translationErrorMm(r.T_flange_cam_closed_form, obs.ground_truth->T_flange_cam));
    // Measured (seeds 1, 2, 3): 0.0061°, 0.0086°, 0.0059° and 0.076, 0.078, 0.073 mm; bounds at about
    // twice the worst. The closed form, which cannot drop the corrupted views, is off by 0.4–2.6°.
    EXPECT_LE(rot, 0.015) << "seed " << seed;
    EXPECT_LE(tr, 0.15) << "seed " << seed;
    EXPECT_EQ(r.outlier_views, obs.ground_truth->corrupted_views) << "seed " << seed;
  }
}

TEST(HandEye, CovarianceBoundsCoverTheTrueError) {
  // 50 seeded trials; a 1-σ per-axis bound holds with probability 0.683 for a Gaussian error, and
  // |e| ≤ sqrt(trace Σ) holds with probability ≈ 0.61 for a near-isotropic 3-D one.
  const int trials = 50;
  int axis_in = 0, axis_total = 0, rot_norm_in = 0, trans_norm_in = 0;
  for (int t = 0; t < trials; ++t) {
    SimulationParams sp;
    sp.num_views = 10;
    sp.noise_px = 0.2;
    sp.seed = 1000 + static_cast<std::uint64_t>(t);
    const HandEyeObservations obs = simulateObservations(sp);
    const HandEyeResult r = calibrateHandEye(obs);
    ASSERT_TRUE(r.covariance_valid);
    const Eigen::Isometry3d& X = obs.ground_truth->T_flange_cam;
    const Eigen::AngleAxisd d(X.linear() * r.T_flange_cam.linear().transpose());  // R = exp(e) R̂
    const Eigen::Vector3d e_rot_deg = d.angle() * d.axis() * 180.0 / kPi;
    const Eigen::Vector3d e_trans_mm = (X.translation() - r.T_flange_cam.translation()) * 1000.0;
    for (int k = 0; k < 3; ++k) {
      axis_in += std::abs(e_rot_deg[k]) <= r.sigma_rot_deg[k] ? 1 : 0;
      axis_in += std::abs(e_trans_mm[k]) <= r.sigma_trans_mm[k] ? 1 : 0;
      axis_total += 2;
    }
    rot_norm_in += e_rot_deg.norm() <= r.sigma_rot_total_deg ? 1 : 0;
    trans_norm_in += e_trans_mm.norm() <= r.sigma_trans_total_mm ? 1 : 0;
  }
  const double axis_frac = static_cast<double>(axis_in) / axis_total;
  const double rot_frac = static_cast<double>(rot_norm_in) / trials;
  const double trans_frac = static_cast<double>(trans_norm_in) / trials;
  fmt::print(
      "covariance coverage over {} trials: per-axis 1-sigma {:.3f} (Gaussian 0.683), "
      "|rotation error| <= sigma_total {:.2f}, |translation error| <= sigma_total {:.2f}\n",
      trials, axis_frac, rot_frac, trans_frac);
  RecordProperty("coverage_per_axis", fmt::format("{:.3f}", axis_frac));
  EXPECT_GT(axis_frac, 0.55);
  EXPECT_LT(axis_frac, 0.82);  // not uselessly conservative either
  EXPECT_GT(rot_frac, 0.5);
  EXPECT_GT(trans_frac, 0.5);
}

TEST(HandEye, JointZeroOffsetsCanBeRefined) {
  // The true arm has small zero offsets on joints 2..6 that the nominal table does not know.
  RobotModel truth = lwr4Nominal();
  const double offsets_deg[7] = {0, 0.3, -0.2, 0.25, 0.15, -0.3, 0};
  for (int i = 0; i < 7; ++i) truth.joints[static_cast<std::size_t>(i)].theta_offset_rad = offsets_deg[i] * kPi / 180.0;
  SimulationParams sp;
  sp.num_views = 30;
  sp.noise_px = 0.1;
  HandEyeObservations obs = simulateObservations(sp, truth);
  obs.robot = lwr4Nominal();
  HandEyeParams plain;
  const HandEyeResult r0 = calibrateHandEye(obs, plain);
  HandEyeParams with;
  with.estimate_joint_offsets = true;
  const HandEyeResult r1 = calibrateHandEye(obs, with);
  const double e0 = translationErrorMm(r0.T_flange_cam, obs.ground_truth->T_flange_cam);
  const double e1 = translationErrorMm(r1.T_flange_cam, obs.ground_truth->T_flange_cam);
  fmt::print("joint offsets: rms {:.3f} px -> {:.3f} px, X translation error {:.3f} mm -> {:.3f} mm\n", r0.rms_px,
             r1.rms_px, e0, e1);
  EXPECT_LT(r1.rms_px, r0.rms_px);
  EXPECT_LT(r1.rms_px, 0.15);
  ASSERT_EQ(r1.joint_offsets_rad.size(), 7);
  for (int i = 1; i < 6; ++i)
    EXPECT_NEAR(r1.joint_offsets_rad[i] * 180.0 / kPi, offsets_deg[i], 0.05) << "joint " << i + 1;
}

// ---------------------------------------------------------------- bad input

class HandEyeBadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    SimulationParams sp;
    sp.num_views = 8;
    obs = simulateObservations(sp);
  }
  HandEyeObservations obs;
};

TEST_F(HandEyeBadInput, TooFewViews) {
  obs.views.resize(2);
  EXPECT_EQ(errorOf([&] { calibrateHandEye(obs); }), "hand-eye: 2 views given, at least 3 needed");
}

TEST_F(HandEyeBadInput, ParallelRotationAxesAreDegenerate) {
  // Only joint 7 moves: every relative flange rotation is about the flange z axis.
  const Eigen::VectorXd q0 = obs.views[0].q_rad;
  HandEyeObservations bad = obs;
  bad.views.clear();
  for (double d : {-0.4, -0.2, 0.0, 0.2, 0.4}) {
    Eigen::VectorXd q = q0;
    q[6] += d;
    bad.views.push_back(renderView(obs, q, obs.ground_truth->T_flange_cam, obs.ground_truth->T_base_plate, false));
  }
  const std::string msg = errorOf([&] { calibrateHandEye(bad); });
  EXPECT_NE(msg.find("parallel"), std::string::npos) << msg;
  EXPECT_NE(msg.find("degenerate"), std::string::npos) << msg;
}

TEST_F(HandEyeBadInput, NoRotationBetweenViewsIsDegenerate) {
  HandEyeObservations bad = obs;
  for (auto& v : bad.views) v = obs.views[0];
  const std::string msg = errorOf([&] { calibrateHandEye(bad); });
  EXPECT_NE(msg.find("degenerate"), std::string::npos) << msg;
}

TEST_F(HandEyeBadInput, MissingDots) {
  obs.views[3].dots_left_px.pop_back();
  EXPECT_EQ(errorOf([&] { calibrateHandEye(obs); }),
            "view 3: 62 left dots given, plate has 63 (an unseen dot is still an entry, marked unseen)");
}

TEST_F(HandEyeBadInput, TooFewSeenDots) {
  obs.views[2].seen_left.assign(obs.views[2].dots_left_px.size(), false);
  for (std::size_t k = 0; k < 5; ++k) obs.views[2].seen_left[k] = true;
  EXPECT_EQ(errorOf([&] { calibrateHandEye(obs); }), "view 2: 5 left dots seen, at least 6 needed");
  obs.views[2].seen_left.resize(10);
  EXPECT_EQ(errorOf([&] { calibrateHandEye(obs); }), "view 2: 10 left seen flags for 63 dots");
}

TEST_F(HandEyeBadInput, UnseenDotsAreIgnored) {
  // An unseen dot's entry may hold anything: it must not move the result.
  const HandEyeResult before = calibrateHandEye(obs);
  obs.views[1].seen_left.assign(obs.views[1].dots_left_px.size(), true);
  obs.views[1].seen_left[7] = false;
  obs.views[1].dots_left_px[7] = Eigen::Vector2d(1e6, -1e6);
  const HandEyeResult after = calibrateHandEye(obs);
  EXPECT_LT(rotationErrorDeg(before.T_flange_cam, after.T_flange_cam), 0.01);
  EXPECT_LT(translationErrorMm(before.T_flange_cam, after.T_flange_cam), 0.1);
  EXPECT_LT(after.rms_px, 2.0 * before.rms_px + 0.1);
}

TEST_F(HandEyeBadInput, NonFiniteDot) {
  obs.views[1].dots_left_px[5].x() = std::nan("");
  EXPECT_EQ(errorOf([&] { calibrateHandEye(obs); }), "view 1: left dot 5 is not finite");
}

TEST_F(HandEyeBadInput, JointOutsideLimits) {
  obs.views[4].q_rad[1] = 2.5;
  EXPECT_EQ(errorOf([&] { calibrateHandEye(obs); }), "view 4: joint 2 angle 2.500 rad outside limit ±2.094");
}

TEST_F(HandEyeBadInput, WrongJointCount) {
  obs.views[2].q_rad.resize(6);
  EXPECT_NE(errorOf([&] { calibrateHandEye(obs); }).find("view 2: 6 joint angles given"), std::string::npos);
}

TEST_F(HandEyeBadInput, ZeroPlateSpacing) {
  obs.plate.spacing_m = 0.0;
  EXPECT_EQ(errorOf([&] { calibrateHandEye(obs); }), "plate: spacing_m 0 must be > 0");
  DotPlate p;
  p.spacing_m = 0.0;
  EXPECT_EQ(errorOf([&] { simulateObservations(SimulationParams{}, lwr4Nominal(), obs.camera, p); }),
            "plate: spacing_m 0 must be > 0");
}

TEST_F(HandEyeBadInput, BadIntrinsics) {
  obs.camera.left.fx = 0.0;
  EXPECT_NE(errorOf([&] { calibrateHandEye(obs); }).find("camera left: focal lengths"), std::string::npos);
}

// A refinement Ceres cannot run is a diverged solve: here every right-camera dot is behind the
// right camera (turned about its y axis), so no residual can be evaluated at the start.
TEST_F(HandEyeBadInput, FailedRefinementIsDiverged) {
  SimulationParams sp;
  sp.num_views = 8;
  sp.stereo = true;
  HandEyeObservations bad = simulateObservations(sp);
  bad.camera.T_left_right.linear() = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitY()).toRotationMatrix();
  try {
    calibrateHandEye(bad);
    ADD_FAILURE() << "no error";
  } catch (const facet::Error& e) {
    EXPECT_EQ(e.code(), facet::ErrorCode::kDiverged) << e.what();
    EXPECT_NE(std::string(e.what()).find("Ceres refinement failed"), std::string::npos) << e.what();
  }
}

// Every bad calibration file is ErrorCode::kInvalidFile, bad plates and robot tables inside it too.
TEST_F(HandEyeBadInput, BadFilesAreInvalidFileErrors) {
  const auto codeOf = [](auto&& f) -> std::optional<facet::ErrorCode> {
    try {
      f();
    } catch (const facet::Error& e) {
      return e.code();
    }
    return std::nullopt;
  };
  const std::string path = tempPath("bad_file.json");
  const auto write = [&](const char* text) { std::ofstream(path) << text; };
  const std::optional<facet::ErrorCode> kFile = facet::ErrorCode::kInvalidFile;
  EXPECT_EQ(codeOf([&] { loadObservations(tempPath("does_not_exist.json")); }), kFile);
  EXPECT_EQ(codeOf([&] { loadHandEye(tempPath("does_not_exist.json")); }), kFile);
  EXPECT_EQ(codeOf([&] { loadRobotModel(tempPath("does_not_exist.json")); }), kFile);
  EXPECT_EQ(codeOf([&] { saveObservations(obs, tempPath("no_such_dir/obs.json")); }), kFile);
  write("{ not json");
  EXPECT_EQ(codeOf([&] { loadObservations(path); }), kFile);
  EXPECT_EQ(codeOf([&] { loadRobotModel(path); }), kFile);
  EXPECT_EQ(codeOf([&] { parseObservations("[1, 2]", "test"); }), kFile);
  write(R"({"plate": {"rows": 7, "cols": 9, "spacing_m": 0.0}, "views": []})");
  EXPECT_EQ(codeOf([&] { loadObservations(path); }), kFile);
  write(R"({"rows": 7, "cols": 9, "spacing_m": 0.0})");
  EXPECT_EQ(codeOf([&] { loadPlate(path); }), kFile);
  write(R"({"joints": [{"a_m": 0, "d_m": 0, "alpha_rad": 0, "q_min_rad": 1, "q_max_rad": -1}]})");
  EXPECT_EQ(codeOf([&] { loadRobotModel(path); }), kFile);
  write(R"({"T_flange_cam": [[1, 0, 0, 0], [0, 2, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]})");
  EXPECT_EQ(codeOf([&] { loadHandEye(path); }), kFile);
  std::remove(path.c_str());
}

TEST_F(HandEyeBadInput, FilesNameTheProblem) {
  const std::string path = tempPath("bad_obs.json");
  {
    std::ofstream f(path);
    f << R"({"plate": {"rows": 7, "cols": 9, "spacing_m": 0.0}, "views": []})";
  }
  EXPECT_NE(errorOf([&] { loadObservations(path); }).find("spacing_m 0 must be > 0"), std::string::npos);
  {
    std::ofstream f(path);
    f << R"({"plate": {"rows": 7, "cols": 9, "spacing_m": 0.02}, "views": [{"q_rad": [0,0,0,0,0,0,0], "dots_left_px": [[1,2], [3]]}]})";
  }
  EXPECT_NE(errorOf([&] { loadObservations(path); }).find("view 0, dots_left_px: dot 1 is not [u, v] or null"),
            std::string::npos);
  {
    std::ofstream f(path);
    f << "{ not json";
  }
  EXPECT_NE(errorOf([&] { loadObservations(path); }).find("invalid JSON"), std::string::npos);
  EXPECT_NE(errorOf([&] { loadObservations(tempPath("does_not_exist.json")); }).find("cannot open"), std::string::npos);
  std::remove(path.c_str());
}

// ---------------------------------------------------------------- files

TEST(HandEyeFiles, ObservationsRoundTrip) {
  SimulationParams sp;
  sp.num_views = 6;
  sp.stereo = true;
  sp.outlier_fraction = 0.2;
  const HandEyeObservations obs = simulateObservations(sp);
  const std::string path = tempPath("obs.json");
  saveObservations(obs, path);
  const HandEyeObservations back = loadObservations(path);
  ASSERT_EQ(back.views.size(), obs.views.size());
  for (std::size_t v = 0; v < obs.views.size(); ++v) {
    EXPECT_TRUE(back.views[v].q_rad.isApprox(obs.views[v].q_rad, 1e-15));
    ASSERT_EQ(back.views[v].dots_right_px.size(), obs.views[v].dots_right_px.size());
    for (std::size_t k = 0; k < obs.views[v].dots_left_px.size(); ++k)
      EXPECT_TRUE(back.views[v].dots_left_px[k].isApprox(obs.views[v].dots_left_px[k], 1e-15));
  }
  ASSERT_TRUE(back.ground_truth.has_value());
  EXPECT_LT(rotationErrorDeg(back.ground_truth->T_flange_cam, obs.ground_truth->T_flange_cam), 1e-9);
  EXPECT_EQ(back.ground_truth->corrupted_views, obs.ground_truth->corrupted_views);
  EXPECT_EQ(back.plate.rows, obs.plate.rows);
  EXPECT_EQ(back.plate.code, obs.plate.code);
  EXPECT_DOUBLE_EQ(back.plate.marker_diameter_m, obs.plate.marker_diameter_m);
  EXPECT_DOUBLE_EQ(back.camera.left.fx, obs.camera.left.fx);
  std::remove(path.c_str());
}

TEST(HandEyeFiles, UnseenDotsRoundTripAsNull) {
  SimulationParams sp;
  sp.num_views = 4;
  sp.stereo = true;
  sp.min_visible_fraction = 0.6;
  sp.seed = 3;
  HandEyeObservations obs = simulateObservations(sp);
  obs.views[0].seen_left.assign(obs.views[0].dots_left_px.size(), true);
  obs.views[0].seen_left[4] = false;
  const std::string text = toJson(obs);
  EXPECT_NE(text.find("null"), std::string::npos);
  const HandEyeObservations back = parseObservations(text, "(test)");
  for (std::size_t v = 0; v < obs.views.size(); ++v) {
    EXPECT_EQ(back.views[v].seen_left, obs.views[v].seen_left) << v;
    EXPECT_EQ(back.views[v].seen_right, obs.views[v].seen_right) << v;
  }
}

// The observation file keeps its own camera keys (fx_px, ..., width_px) and order, and the
// default camera is the nominal N10 of the sensor module.
TEST(HandEyeFiles, CameraKeysAreUnchanged) {
  HandEyeObservations obs;
  EXPECT_EQ(obs.camera.left, facet::sensor::nominalEnsensoN10().camera.left);
  EXPECT_EQ(obs.camera.right, facet::sensor::nominalEnsensoN10().camera.right);
  EXPECT_TRUE(obs.camera.T_left_right.isApprox(facet::sensor::nominalEnsensoN10().camera.T_left_right));
  obs.camera.left = {.width = 640, .height = 400, .fx = 501.5, .fy = 502.5, .cx = 320.25, .cy = 200.75};
  const std::string text = toJson(obs);
  EXPECT_NE(text.find(R"("left": {
      "fx_px": 501.5,
      "fy_px": 502.5,
      "cx_px": 320.25,
      "cy_px": 200.75,
      "width_px": 640,
      "height_px": 400
    },)"),
            std::string::npos)
      << text.substr(0, 1500);
  const HandEyeObservations back = parseObservations(text, "test");
  EXPECT_EQ(back.camera.left, obs.camera.left);
  EXPECT_EQ(back.camera.right, obs.camera.right);
}

TEST(HandEyeFiles, ResultRoundTrip) {
  SimulationParams sp;
  sp.num_views = 10;
  const HandEyeObservations obs = simulateObservations(sp);
  const HandEyeResult r = calibrateHandEye(obs);
  const std::string path = tempPath("result.json");
  saveHandEyeResult(r, HandEyeParams{}, path);
  const Eigen::Isometry3d X = loadHandEye(path);
  EXPECT_LT(rotationErrorDeg(X, r.T_flange_cam), 1e-9);
  EXPECT_LT(translationErrorMm(X, r.T_flange_cam), 1e-9);
  std::remove(path.c_str());
}

TEST(HandEyeFiles, ShippedFilesLoad) {
  const std::string dir = std::string(FACET_SOURCE_DIR) + "/calib/";
  const DotPlate plate = loadPlate(dir + "plate.json");
  EXPECT_EQ(plate.rows, DotPlate{}.rows);
  EXPECT_EQ(plate.cols, DotPlate{}.cols);
  EXPECT_DOUBLE_EQ(plate.spacing_m, DotPlate{}.spacing_m);
  EXPECT_EQ(plate.code, DotPlate{}.code);  // calib/plate.json is the built-in plate, code included
  EXPECT_DOUBLE_EQ(plate.marker_diameter_m, DotPlate{}.marker_diameter_m);
  EXPECT_DOUBLE_EQ(plate.dot_diameter_m, DotPlate{}.dot_diameter_m);
  const Eigen::Isometry3d X = loadHandEye(dir + "hand_eye.json");
  // Produced by `facet calibrate` on simulated views of nominalFlangeCam().
  // Measured: 0.0024° and 0.021 mm, within the 1-σ the file states (0.0041°, 0.045 mm).
  EXPECT_LT(rotationErrorDeg(X, nominalFlangeCam()), 0.01);
  EXPECT_LT(translationErrorMm(X, nominalFlangeCam()), 0.1);
}

// ---------------------------------------------------------------- internals

#include "calib/internal/self_check.hpp"

TEST(HandEyeInternals, AnalyticJacobianMatchesAutoDiff) {
  SimulationParams sp;
  sp.num_views = 5;
  const HandEyeObservations obs = simulateObservations(sp);
  // Away from the solution too, so the residuals are not small.
  Eigen::Isometry3d X = obs.ground_truth->T_flange_cam;
  X.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d(1, -1, 2).normalized()).toRotationMatrix() * X.linear();
  X.translation() += Eigen::Vector3d(0.004, -0.003, 0.002);
  const double mismatch = facet::calib::internal::dotJacobianMismatch(obs, X, obs.ground_truth->T_base_plate);
  EXPECT_LT(mismatch, 1e-6);
}
