#pragma once
// Standard-DH forward kinematics templated on the scalar, so Ceres can differentiate through the
// joint zero offsets. Not API.
#include "facet/robot/kinematics.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace facet::robot {

/// T_base_flange for joint angles theta_i = q_i + offset_i + theta_offset_i.
template <typename T>
Eigen::Transform<T, 3, Eigen::Isometry> forwardKinematicsT(const RobotModel& robot, const Eigen::VectorXd& q_rad,
                                                           const T* joint_offsets_rad) {
  using std::cos;
  using std::sin;
  Eigen::Transform<T, 3, Eigen::Isometry> T_base_link = Eigen::Transform<T, 3, Eigen::Isometry>::Identity();
  for (std::size_t i = 0; i < robot.joints.size(); ++i) {
    const DhJoint& j = robot.joints[i];
    T theta = T(q_rad[static_cast<Eigen::Index>(i)] + j.theta_offset_rad);
    if (joint_offsets_rad != nullptr) theta += joint_offsets_rad[i];
    const T ct = cos(theta);
    const T st = sin(theta);
    const double ca = std::cos(j.alpha_rad);
    const double sa = std::sin(j.alpha_rad);
    Eigen::Matrix<T, 4, 4> m;
    m << ct, -st * ca, st * sa, T(j.a_m) * ct, st, ct * ca, -ct * sa, T(j.a_m) * st, T(0), T(sa), T(ca), T(j.d_m), T(0),
        T(0), T(0), T(1);
    Eigen::Transform<T, 3, Eigen::Isometry> step;
    step.matrix() = m;
    T_base_link = T_base_link * step;
  }
  return T_base_link;
}

}  // namespace facet::robot
