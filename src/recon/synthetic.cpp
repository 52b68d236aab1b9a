// Analytic ray casting of planar B-Rep faces into an organized cloud, with depth noise and holes.
#include "facet/recon/synthetic.hpp"

#include <cmath>
#include <limits>
#include <random>

#include "facet/brep/geometry.hpp"

namespace facet::recon {

OrganizedCloud renderCloud(const brep::BRep& scene, const sensor::PinholeCamera& K,
                           const Eigen::Isometry3d& T_world_cam, const SyntheticNoise& noise,
                           std::vector<brep::FaceId>* face_ids) {
  struct CamFace {
    Eigen::Vector3d n_cam;
    double d_cam;
    brep::FaceId id;
    brep::FacePolygon fp;
    Eigen::Vector2d lo, hi;  // bounding box of the outer ring: most rays miss it, cheaper than contains()
  };
  std::vector<CamFace> faces;
  const Eigen::Isometry3d T_cam_world = T_world_cam.inverse();
  for (std::size_t f = 0; f < scene.faces().size(); ++f) {
    brep::FacePolygon fp = brep::facePolygon(scene, static_cast<brep::Index>(f));
    const brep::Plane& pl = scene.faces()[f].plane;
    const Eigen::Vector3d n_cam = T_cam_world.linear() * pl.normal;
    const double d_cam = pl.offset_m + n_cam.dot(T_cam_world.translation());
    // Transform the plane frame to the camera frame so rays test containment in the face's own 2D frame.
    fp.frame.origin = T_cam_world * fp.frame.origin;
    fp.frame.u = T_cam_world.linear() * fp.frame.u;
    fp.frame.v = T_cam_world.linear() * fp.frame.v;
    fp.frame.normal = n_cam;
    Eigen::Vector2d lo = fp.polygon.outer.front(), hi = lo;
    for (const auto& q : fp.polygon.outer) {
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
    faces.push_back({n_cam, d_cam, scene.faces()[f].id, std::move(fp), lo, hi});
  }
  OrganizedCloud cloud;
  cloud.width = K.width;
  cloud.height = K.height;
  cloud.intrinsics = K;
  cloud.points.assign(static_cast<std::size_t>(K.width) * static_cast<std::size_t>(K.height),
                      Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
  if (face_ids) face_ids->assign(cloud.points.size(), brep::kNoFace);
  std::mt19937 rng(noise.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double cos_max = std::cos(noise.incidence_max_rad);
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d ray((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      double best_t = std::numeric_limits<double>::infinity();
      double best_cos = 0.0;
      brep::FaceId best_id = brep::kNoFace;
      for (const CamFace& f : faces) {
        const double denom = f.n_cam.dot(ray);
        if (std::abs(denom) < 1e-9) continue;
        const double t = f.d_cam / denom;
        if (!(t > 0) || t >= best_t) continue;
        const Eigen::Vector3d p = t * ray;
        const Eigen::Vector2d q = f.fp.frame.toPlane(p);
        if ((q.array() < f.lo.array()).any() || (q.array() > f.hi.array()).any()) continue;
        if (!brep::contains(f.fp.polygon, q)) continue;
        best_t = t;
        best_cos = std::abs(denom) / ray.norm();
        best_id = f.id;
      }
      if (!std::isfinite(best_t) || best_cos < cos_max) continue;
      const std::size_t pix =
          static_cast<std::size_t>(v) * static_cast<std::size_t>(K.width) + static_cast<std::size_t>(u);
      if (face_ids) (*face_ids)[pix] = best_id;
      const double z = best_t + (noise.sigma_min_m + noise.sigma_k_per_m * best_t * best_t) * gauss(rng);
      cloud.points[static_cast<std::size_t>(v) * static_cast<std::size_t>(K.width) + static_cast<std::size_t>(u)] =
          (z * ray).cast<float>();
    }
  }
  std::uniform_real_distribution<double> uu(0.0, K.width), vv(0.0, K.height), rr(0.5, 1.5);
  for (int h = 0; h < noise.holes; ++h) {
    const double cu = uu(rng), cv = vv(rng), r = noise.hole_radius_px * rr(rng);
    for (int v = std::max(0, static_cast<int>(cv - r)); v <= std::min(K.height - 1, static_cast<int>(cv + r)); ++v) {
      for (int u = std::max(0, static_cast<int>(cu - r)); u <= std::min(K.width - 1, static_cast<int>(cu + r)); ++u) {
        if ((u - cu) * (u - cu) + (v - cv) * (v - cv) <= r * r) {
          cloud.points[static_cast<std::size_t>(v) * static_cast<std::size_t>(K.width) + static_cast<std::size_t>(u)] =
              Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
          if (face_ids)
            (*face_ids)[static_cast<std::size_t>(v) * static_cast<std::size_t>(K.width) + static_cast<std::size_t>(u)] =
                brep::kNoFace;
        }
      }
    }
  }
  return cloud;
}

}  // namespace facet::recon
