#pragma once
/// @file
/// Forward kinematics of a serial arm from a standard (Denavit–Hartenberg) table, with joint limits.
/// The KUKA LWR 4 table lives in calib/kuka_lwr4.json; lwr4Nominal() returns the same values.

#include <Eigen/Geometry>

#include <numbers>
#include <string>
#include <vector>

namespace facet::robot {

/// One revolute joint, standard DH convention: T_{i-1,i} = Rz(theta) Tz(d) Tx(a) Rx(alpha),
/// with theta = q + theta_offset_rad.
struct DhJoint {
  double a_m = 0.0;
  double d_m = 0.0;
  double alpha_rad = 0.0;
  double theta_offset_rad = 0.0;
  double q_min_rad = -std::numbers::pi;  ///< lower joint limit
  double q_max_rad = std::numbers::pi;   ///< upper joint limit
};

struct RobotModel {
  std::string name = "unnamed";
  std::vector<DhJoint> joints;  ///< base to flange
};

/// The KUKA LWR 4 nominal table (design notes): all a = 0,
/// d = (0.3105, 0, 0.40, 0, 0.39, 0, 0.078) m, alpha = (π/2, −π/2, −π/2, π/2, π/2, −π/2, 0),
/// limits ±170° on joints 1, 3, 5, 7 and ±120° on joints 2, 4, 6.
RobotModel lwr4Nominal();

/// Pose of the flange in the robot base, T_base_flange(q). Throws facet::Error when q has the wrong
/// size. Limits are not checked here (see checkJointLimits).
Eigen::Isometry3d forwardKinematics(const RobotModel& robot, const Eigen::VectorXd& q_rad);

/// Throws facet::Error naming the first joint outside its limits, e.g.
/// "view 4: joint 2 angle 2.500 rad outside limit ±2.094". `context` prefixes the message.
void checkJointLimits(const RobotModel& robot, const Eigen::VectorXd& q_rad, const std::string& context = "");

/// Throws facet::Error on an empty table or inverted limits.
void validateRobotModel(const RobotModel& robot);

/// JSON: {"name": ..., "convention": "dh_standard", "joints": [{"a_m", "d_m", "alpha_rad",
/// "theta_offset_rad", "q_min_rad", "q_max_rad"}, ...]}. Both throw facet::Error with code
/// ErrorCode::kInvalidFile on a file that cannot be read, parsed or written, or holds a bad table.
RobotModel loadRobotModel(const std::string& path);
void saveRobotModel(const RobotModel& robot, const std::string& path);

}  // namespace facet::robot
