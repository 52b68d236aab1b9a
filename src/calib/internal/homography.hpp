#pragma once
// Plane-to-image homography by the normalised DLT (Hartley & Zisserman, "Multiple View Geometry",
// alg. 4.2), shared by the plate pose and the plate's detection in an image. Not API.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <vector>

namespace facet::calib::internal {

/// H with dst ≃ H · src (homogeneous), from ≥ 4 point pairs. Throws facet::Error when the points
/// coincide or are too few.
Eigen::Matrix3d fitHomography(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst);

/// H · p, dehomogenised.
inline Eigen::Vector2d applyHomography(const Eigen::Matrix3d& H, const Eigen::Vector2d& p) {
  return (H * p.homogeneous()).hnormalized();
}

}  // namespace facet::calib::internal
