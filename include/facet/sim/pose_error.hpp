#pragma once
/// @file
/// Where the robot says the camera is, beside where it is. The simulated sensor captures
/// at the TRUE pose, FK(q) · X with the calibration files' DH table and hand-eye X; facet (the
/// reconstruction into the world frame, the tracker, the planner's "where am I") gets the pose the
/// robot REPORTS:
///
///     T_world_cam_reported = T_world_base · FK_perturbed(q + encoder noise) · X_calibrated
///
/// - encoder noise: Gaussian per joint, drawn per view (σ `joint_sigma_deg`);
/// - FK_perturbed: the DH table with its a, d (σ `dh_length_sigma_m`) and α, θ offsets
///   (σ `dh_angle_sigma_deg`) perturbed once per run;
/// - X_calibrated: calib::calibrateHandEye on simulated dot observations (calib::simulateObservations,
///   rendered from the true robot and X, seeded per run), solved with the perturbed robot's reported
///   flange poses, so X absorbs part of the robot's error and adds its own, as on the real cell.
/// The base pose in the world (T_world_base) is taken as known exactly.

#include <facet/calib/hand_eye.hpp>
#include <facet/robot/kinematics.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace facet::sim {

/// `none`: the reported pose is the true one (the simulation before the robot's pose error was modelled). `robot`: the errors
/// of a calibrated LWR 4 cell, the defaults of PoseErrorParams::robot().
enum class PoseErrorLevel { kNone, kRobot };
std::string_view poseErrorLevelName(PoseErrorLevel level);  ///< "none", "robot"
/// The level named "none" or "robot"; throws facet::Error (kInvalidArgument) naming `context` otherwise.
PoseErrorLevel parsePoseErrorLevel(const std::string& name, const std::string& context);

struct PoseErrorParams {
  /// The level the fields were set from (for reports); the fields decide what is applied.
  PoseErrorLevel level = PoseErrorLevel::kNone;
  double scale = 1.0;               ///< multiplies every σ below (joints, DH, dots); 0 turns them off
  double joint_sigma_deg = 0.0;     ///< encoder noise per joint, drawn per view (robot: 0.02°)
  double dh_length_sigma_m = 0.0;   ///< DH a and d, perturbed once per run (robot: 0.5 mm)
  double dh_angle_sigma_deg = 0.0;  ///< DH α and θ offset, perturbed once per run (robot: 0.05°)
  /// X from calibrateHandEye on simulated dots (robot: true); false: the true X.
  bool calibrate_hand_eye = false;
  int hand_eye_views = 20;             ///< robot poses of that calibration
  double hand_eye_dot_sigma_px = 0.2;  ///< dot noise of its observations (times `scale`)

  static PoseErrorParams none();
  static PoseErrorParams robot();
  static PoseErrorParams forLevel(PoseErrorLevel level);
  /// True when the reported pose is the true one (nothing drawn, no calibration run).
  bool exact() const;
  /// Throws facet::Error naming the field on a negative or non-finite value, or fewer than 3 views.
  void check() const;
};

/// Camera poses against the true ones over views: sums and maxima, so runs add up (mean = sum / views).
struct PoseErrorStats {
  std::size_t views = 0;
  double translation_sum_mm = 0.0, rotation_sum_deg = 0.0;
  double translation_max_mm = 0.0, rotation_max_deg = 0.0;

  void add(const Eigen::Isometry3d& T_true, const Eigen::Isometry3d& T);
  double meanTranslation_mm() const;
  double meanRotation_deg() const;
  PoseErrorStats& operator+=(const PoseErrorStats& o);
};

/// A run's pose errors: the pose facet was told and the pose the tracker integrated each view at
/// (after its registration) against the true one, and the calibrated X against the true X.
struct PoseErrorSummary {
  std::string level = "none";  ///< PoseErrorParams::level of the run ("mixed" once different ones are added)
  PoseErrorStats reported;     ///< the robot's report
  PoseErrorStats integrated;   ///< after the tracker's registration (the reported pose with it off)
  std::size_t runs = 0;        ///< runs added whose X was calibrated (the hand-eye figures are their sums)
  double hand_eye_translation_sum_mm = 0.0, hand_eye_rotation_sum_deg = 0.0;

  double meanHandEyeTranslation_mm() const;
  double meanHandEyeRotation_deg() const;
  PoseErrorSummary& operator+=(const PoseErrorSummary& o);
};
/// "pose error robot: mean 2.1 mm 0.040 deg, max 4.0 mm 0.080 deg over 12 views; calibrated X off by
/// 1.2 mm 0.030 deg": one line for reports.
std::string describePoseError(const PoseErrorSummary& summary);

/// One run's robot errors, drawn from its seed; turns a view's joint angles into the true and the
/// reported camera pose.
class PoseErrorModel {
 public:
  /// @param robot the DH table of the robot as it is (the calibration file's)
  /// @param T_flange_cam the true hand-eye X (the calibration file's)
  /// @param seed the run's: the DH perturbation and the hand-eye observations
  /// Throws facet::Error on bad params or a hand-eye calibration that fails (naming it).
  PoseErrorModel(const robot::RobotModel& robot, const Eigen::Isometry3d& T_flange_cam, const PoseErrorParams& params,
                 std::uint64_t seed);

  struct Poses {
    Eigen::Isometry3d T_world_cam_true = Eigen::Isometry3d::Identity();      ///< where the camera is
    Eigen::Isometry3d T_world_cam_reported = Eigen::Isometry3d::Identity();  ///< where the robot says it is
    Eigen::VectorXd q_reported_rad;                                          ///< the encoders' reading
  };
  /// @param T_world_base the robot base in the world (known exactly)
  /// @param q_rad the joint angles the arm is at
  /// @param view_seed this view's encoder noise
  Poses poses(const Eigen::Isometry3d& T_world_base, const Eigen::VectorXd& q_rad, std::uint64_t view_seed) const;

  const PoseErrorParams& params() const { return params_; }
  const robot::RobotModel& trueRobot() const { return true_robot_; }
  const robot::RobotModel& reportedRobot() const { return reported_robot_; }  ///< the perturbed DH table
  const Eigen::Isometry3d& trueFlangeCam() const { return true_X_; }
  const Eigen::Isometry3d& reportedFlangeCam() const { return reported_X_; }  ///< X the robot's pose goes through
  /// The calibration that gave reportedFlangeCam() (none when params().calibrate_hand_eye is false).
  const std::optional<calib::HandEyeResult>& handEye() const { return hand_eye_; }

 private:
  PoseErrorParams params_;
  robot::RobotModel true_robot_, reported_robot_;
  Eigen::Isometry3d true_X_ = Eigen::Isometry3d::Identity(), reported_X_ = Eigen::Isometry3d::Identity();
  std::optional<calib::HandEyeResult> hand_eye_;
};

}  // namespace facet::sim
