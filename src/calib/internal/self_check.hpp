#pragma once
// Test hooks of the hand-eye module. Not API.
#include "facet/calib/hand_eye.hpp"

namespace facet::calib::internal {

/// Largest absolute difference between the hand-derived and the auto-differentiated Jacobians (and
/// residuals) of the dot reprojection cost, over every dot of every view, left and right camera,
/// evaluated at the given X and plate pose.
double dotJacobianMismatch(const HandEyeObservations& obs, const Eigen::Isometry3d& T_flange_cam,
                           const Eigen::Isometry3d& T_base_plate);

}  // namespace facet::calib::internal
