#pragma once
/// @file
/// Synthetic organized clouds of planar scenes, ray cast analytically: for tests and benchmarks.

#include <facet/brep/brep.hpp>
#include <facet/recon/cloud.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace facet::recon {

struct SyntheticNoise {
  double sigma_min_m = 0.0003;  ///< depth noise σ(z) = sigma_min_m + sigma_k_per_m · z² (Gaussian, along z)
  double sigma_k_per_m = 0.0015;
  double incidence_max_rad = 1.3;  ///< surfaces seen more obliquely than this are not measured
  int holes = 20;                  ///< random round NaN holes ...
  double hole_radius_px = 6.0;     ///< ... of about this radius
  std::uint32_t seed = 1;
};

/// Ray casts the faces of `scene` (world frame) from T_world_cam through K. Pixels that hit nothing
/// are NaN. With face_ids, also the ID of the face seen at each pixel (brep::kNoFace for none or a hole).
OrganizedCloud renderCloud(const brep::BRep& scene, const sensor::PinholeCamera& K,
                           const Eigen::Isometry3d& T_world_cam, const SyntheticNoise& noise = {},
                           std::vector<brep::FaceId>* face_ids = nullptr);

}  // namespace facet::recon
