#pragma once
/// @file
/// Camera poses an LWR 4 standing at the table edge can reach: T_world_cam = T_world_base ·
/// T_base_flange(q) · X, with the forward kinematics and the hand-eye X. A view asked for as "look
/// from eye at target" is solved for q (damped least squares, joint limits kept, the roll about the
/// optical axis free), so every pose the simulation and the view planner (nbv) use is one the arm
/// reaches.
#include <facet/sensor/camera.hpp>

#include <facet/robot/kinematics.hpp>

#include <Eigen/Geometry>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace facet::robot {

struct RobotSetup {
  RobotModel robot = lwr4Nominal();
  /// Robot base in the world: behind the middle of the table's near long edge (the edge is at
  /// y = −0.40 m, the base at y = −0.65 m), at the table's height, base x along world x.
  Eigen::Isometry3d T_world_base = Eigen::Translation3d(0.0, -0.65, 0.0) * Eigen::Isometry3d::Identity();
  /// Hand-eye X = T_flange_cam (calib/hand_eye.json when loaded; the calibration's nominal camera otherwise).
  Eigen::Isometry3d T_flange_cam = Eigen::Isometry3d::Identity();
  std::string robot_file;             ///< where the DH table came from ("" = lwr4Nominal())
  std::string hand_eye_file;          ///< where X came from ("" = nominal)
  double min_camera_height_m = 0.25;  ///< camera origin above the table top (collision margin)
};

/// A plausible camera on the LWR 4 flange: 70 mm off the flange axis, 45 mm ahead of the flange
/// face, optical axis tilted 8° towards the tool axis, rotated 90° about it.
Eigen::Isometry3d nominalFlangeCam();

/// Reads X = T_flange_cam from a hand-eye result file (`facet calibrate` writes it; calib/hand_eye.json).
/// Throws facet::Error (kInvalidFile) naming the file and the field.
Eigen::Isometry3d loadHandEye(const std::string& path);

/// Robot from calib/kuka_lwr4.json and X from calib/hand_eye.json in `calib_dir` when they exist, the
/// nominal LWR 4 and camera mount otherwise.
RobotSetup loadRobotSetup(const std::filesystem::path& calib_dir);

/// Camera pose looking at a target (the same as sensor::lookAt).
using sensor::lookAt;

struct ReachedView {
  Eigen::VectorXd q_rad;          ///< joint angles, within limits
  Eigen::Isometry3d T_world_cam;  ///< the pose the arm actually reaches (FK · X)
  double position_error_m = 0.0;  ///< to the pose asked for (0 for joint-space views)
  double axis_error_rad = 0.0;    ///< angle between the optical axes asked for and reached
  double roll_rad = 0.0;          ///< roll about the optical axis the solver picked
};

/// Camera pose for joint angles; throws facet::Error naming the joint outside its limits.
ReachedView viewFromJoints(const RobotSetup& robot, const Eigen::VectorXd& q_rad);

/// Solves for q so the camera sits at `eye` looking at `target` (any roll). Throws facet::Error
/// naming the view (`context`) when no configuration within the limits reaches it within 1 mm and
/// 0.2°.
ReachedView reachView(const RobotSetup& robot, const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                      const std::string& context = "view");

}  // namespace facet::robot
