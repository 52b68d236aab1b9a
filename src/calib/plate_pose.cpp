// Per-view plate pose from its dots: normalised DLT homography (Hartley & Zisserman, "Multiple View
// Geometry", alg. 4.2), decomposed as H ∝ K⁻¹[r1 r2 t] (Zhang 2000), then Gauss–Newton on the
// reprojection error. Eigen only: the problem is 6 unknowns and at most a few hundred points.
#include "calib/internal/homography.hpp"
#include "facet/calib/hand_eye.hpp"
#include "facet/core/error.hpp"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include <cmath>

namespace facet::calib {

namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Similarity that moves the points' centroid to 0 and their mean distance to sqrt(2).
Eigen::Matrix3d normaliser(const std::vector<Eigen::Vector2d>& pts) {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const auto& p : pts) c += p;
  c /= static_cast<double>(pts.size());
  double mean = 0.0;
  for (const auto& p : pts) mean += (p - c).norm();
  mean /= static_cast<double>(pts.size());
  if (!(mean > 1e-12)) throw Error("plate pose: all points coincide");
  const double s = std::sqrt(2.0) / mean;
  Eigen::Matrix3d n;
  n << s, 0, -s * c.x(), 0, s, -s * c.y(), 0, 0, 1;
  return n;
}

Eigen::Matrix3d nearestRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

}  // namespace

namespace internal {

Eigen::Matrix3d fitHomography(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst) {
  if (src.size() != dst.size() || src.size() < 4)
    throw Error(fmt::format("homography: {} and {} points given, at least 4 pairs needed", src.size(), dst.size()));
  const std::size_t n = src.size();
  const Eigen::Matrix3d Ns = normaliser(src);
  const Eigen::Matrix3d Nd = normaliser(dst);
  Eigen::MatrixXd A(2 * static_cast<Eigen::Index>(n), 9);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d s = Ns * src[i].homogeneous();
    const Eigen::Vector3d d = Nd * dst[i].homogeneous();
    const auto r = 2 * static_cast<Eigen::Index>(i);
    A.row(r) << -s.x(), -s.y(), -1, 0, 0, 0, d.x() * s.x(), d.x() * s.y(), d.x();
    A.row(r + 1) << 0, 0, 0, -s.x(), -s.y(), -1, d.y() * s.x(), d.y() * s.y(), d.y();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::VectorXd h = svd.matrixV().col(8);
  Eigen::Matrix3d Hn;
  Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  return Nd.inverse() * Hn * Ns;
}

}  // namespace internal

std::optional<Eigen::Vector2d> project(const sensor::PinholeCamera& camera, const Eigen::Vector3d& p_cam) {
  if (!(p_cam.z() > 1e-9)) return std::nullopt;
  return Eigen::Vector2d(camera.fx * p_cam.x() / p_cam.z() + camera.cx, camera.fy * p_cam.y() / p_cam.z() + camera.cy);
}

Eigen::Isometry3d estimatePlatePose(const sensor::PinholeCamera& camera,
                                    const std::vector<Eigen::Vector3d>& p_plate_all,
                                    const std::vector<Eigen::Vector2d>& dots_px_all, const std::vector<bool>& seen) {
  if (p_plate_all.size() != dots_px_all.size())
    throw Error(fmt::format("plate pose: {} dots given, plate has {}", dots_px_all.size(), p_plate_all.size()));
  if (!seen.empty() && seen.size() != dots_px_all.size())
    throw Error(fmt::format("plate pose: {} seen flags for {} dots", seen.size(), dots_px_all.size()));
  std::vector<Eigen::Vector3d> p_plate;
  std::vector<Eigen::Vector2d> dots_px;
  for (std::size_t k = 0; k < dots_px_all.size(); ++k) {
    if (!dotSeen(seen, k)) continue;
    p_plate.push_back(p_plate_all[k]);
    dots_px.push_back(dots_px_all[k]);
  }
  if (p_plate.size() < 4) throw Error(fmt::format("plate pose: {} dots given, at least 4 needed", p_plate.size()));
  if (!(camera.fx > 0.0) || !(camera.fy > 0.0)) throw Error("plate pose: focal lengths must be > 0");
  const std::size_t n = p_plate.size();

  // Homography plate (x, y) → normalised image coordinates.
  std::vector<Eigen::Vector2d> src(n), dst(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (std::abs(p_plate[i].z()) > 1e-12) throw Error("plate pose: plate dots must have z = 0");
    src[i] = p_plate[i].head<2>();
    dst[i] = Eigen::Vector2d((dots_px[i].x() - camera.cx) / camera.fx, (dots_px[i].y() - camera.cy) / camera.fy);
  }
  const Eigen::Matrix3d H = internal::fitHomography(src, dst);

  const double scale = 2.0 / (H.col(0).norm() + H.col(1).norm());
  if (!std::isfinite(scale)) throw Error("plate pose: degenerate homography (collinear dots?)");
  Eigen::Matrix3d M = H * scale;
  if (M(2, 2) < 0) M = -M;  // plate in front of the camera
  Eigen::Matrix3d R0;
  R0.col(0) = M.col(0);
  R0.col(1) = M.col(1);
  R0.col(2) = M.col(0).cross(M.col(1));
  Eigen::Matrix3d R = nearestRotation(R0);
  Eigen::Vector3d t = M.col(2);

  // Gauss–Newton on reprojection error, R ← exp(ω)·R, t ← t + δt.
  for (int it = 0; it < 20; ++it) {
    Eigen::Matrix<double, 6, 6> JtJ = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> Jtr = Eigen::Matrix<double, 6, 1>::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d Rp = R * p_plate[i];
      const Eigen::Vector3d pc = Rp + t;
      if (!(pc.z() > 1e-9)) throw Error("plate pose: plate behind the camera");
      const double iz = 1.0 / pc.z();
      Eigen::Matrix<double, 2, 3> Jp;
      Jp << camera.fx * iz, 0, -camera.fx * pc.x() * iz * iz, 0, camera.fy * iz, -camera.fy * pc.y() * iz * iz;
      Eigen::Matrix<double, 2, 6> J;
      J.leftCols<3>() = -Jp * skew(Rp);
      J.rightCols<3>() = Jp;
      const Eigen::Vector2d r(camera.fx * pc.x() * iz + camera.cx - dots_px[i].x(),
                              camera.fy * pc.y() * iz + camera.cy - dots_px[i].y());
      JtJ += J.transpose() * J;
      Jtr += J.transpose() * r;
    }
    const Eigen::Matrix<double, 6, 1> step = -JtJ.ldlt().solve(Jtr);
    if (!step.allFinite()) break;
    const Eigen::Vector3d w = step.head<3>();
    if (w.norm() > 1e-15) R = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * R;
    t += step.tail<3>();
    if (step.norm() < 1e-12) break;
  }
  Eigen::Isometry3d T_cam_plate = Eigen::Isometry3d::Identity();
  T_cam_plate.linear() = nearestRotation(R);
  T_cam_plate.translation() = t;
  return T_cam_plate;
}

}  // namespace facet::calib
