#pragma once
// Internal to src/recon: the segmentation handed from the grid segmenter to the face builder.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "facet/recon/cloud.hpp"
#include "facet/recon/reconstruct.hpp"

namespace facet::recon::internal {

/// Plane-fit sums of a set of points: plain ones for the RMS, and weighted by 1/σ(z)² for the fit.
struct PlaneSums {
  double n = 0.0;  // points
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  Eigen::Matrix3d ss = Eigen::Matrix3d::Zero();
  double w = 0.0;  // sum of weights × points
  Eigen::Vector3d sw = Eigen::Vector3d::Zero();
  Eigen::Matrix3d ssw = Eigen::Matrix3d::Zero();

  void add(const PlaneSums& o) {
    n += o.n;
    s += o.s;
    ss += o.ss;
    w += o.w;
    sw += o.sw;
    ssw += o.ssw;
  }
};

/// A plane fitted to sums, its normal pointing towards the camera (origin).
struct PlaneFit {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset_m = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double normalised_mse = 0.0;  // mean of (distance / σ(z))²
  double rms_m = 0.0;           // plain RMS distance
  // Standard deviation of the normal's direction about the plane's shorter in-plane axis: for points
  // with noise σ along the normal it is 1 / sqrt(Σ (x_short / σ)²), scaled up by the measured normalised
  // RMS when that exceeds the model. Small, noisy or far fits have wobbly normals; large ones do not.
  double normal_sigma_rad = 0.0;
  bool ok = false;
};
PlaneFit fitPlane(const PlaneSums& sums);
/// Mean of (distance / σ(z))² of the points in `sums` to the plane n·x = offset_m.
double normalisedMseTo(const PlaneSums& sums, const Eigen::Vector3d& n, double offset_m);

struct Segment {
  PlaneFit plane;
  std::uint64_t pixels = 0;
};

struct Segmentation {
  int width = 0;
  int height = 0;
  std::vector<std::int32_t> labels;  // segment index per pixel, -1 for none
  std::vector<Segment> segments;     // sorted by pixel count, largest first
  int dropped_small = 0;
};

Segmentation segmentPlanes(const OrganizedCloud& cloud, const SegmentationParams& params);

inline double sigmaAt(const SegmentationParams& p, double z) { return p.sigma_min_m + p.sigma_k_per_m * z * z; }

}  // namespace facet::recon::internal
