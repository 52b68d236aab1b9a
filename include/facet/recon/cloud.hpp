#pragma once
/// @file
/// Organized point clouds in the camera frame (z forward, metres), made from PCD files or depth images.
/// A missing measurement is a point with NaN coordinates; its pixel keeps its place in the grid.

#include <facet/sensor/camera.hpp>

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

namespace facet::recon {

/// Pinhole intrinsics in pixels: u = fx * x / z + cx, v = fy * y / z + cy (pixel centres at integers).
/// Row-major organized cloud: points[v * width + u] is the point seen at pixel (u, v), in the camera
/// frame, metres; NaN where nothing was measured.
struct OrganizedCloud {
  int width = 0;
  int height = 0;
  std::vector<Eigen::Vector3f> points;
  /// Intrinsics of the camera that took it, when known (depth images); estimated from the points
  /// (estimateIntrinsics) where missing.
  std::optional<sensor::PinholeCamera> intrinsics;

  const Eigen::Vector3f& at(int u, int v) const {
    return points[static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + static_cast<std::size_t>(u)];
  }
  static bool valid(const Eigen::Vector3f& p) { return p.allFinite(); }
};

/// Plausible depths: anything outside is an error in the input, not a measurement.
struct DepthLimits {
  double depth_min_m = 0.0;   ///< a point must lie strictly in front of the camera (z > this)
  double depth_max_m = 20.0;  ///< z above this is refused as absurd
};

/// Checks an organized cloud: size matches width × height, it is not 1 pixel high (unorganized),
/// it holds at least one finite point, every finite point has depth in (depth_min_m, depth_max_m].
/// Throws facet::Error naming the problem (and the first offending pixel). Returns the number of
/// valid points.
std::size_t checkCloud(const OrganizedCloud& cloud, const DepthLimits& limits = {});

/// Cloud from a 16-bit depth image: z = depth[v * width + u] * depth_scale_m (0 = no measurement).
/// Throws facet::Error when sizes disagree with the intrinsics, depth_scale_m is not positive or a
/// depth lies beyond limits.depth_max_m.
/// The depth is read where it lies (a std::vector converts; so does a NumPy array's buffer).
OrganizedCloud cloudFromDepth(std::span<const std::uint16_t> depth, int width, int height,
                              const sensor::PinholeCamera& K, double depth_scale_m, const DepthLimits& limits = {});
/// Cloud from a float depth image in metres (0 or NaN = no measurement; negative depth is an error).
OrganizedCloud cloudFromDepth(std::span<const float> depth_m, int width, int height, const sensor::PinholeCamera& K,
                              const DepthLimits& limits = {});

/// The cloud's depth image: camera z per pixel (row-major, width × height), NaN where nothing was
/// measured, into `depth_m` (resized; its capacity is kept from call to call), e.g. the measured
/// depth that change::ChangeDetector::classify reads.
void depthOf(const OrganizedCloud& cloud, std::vector<float>& depth_m);

/// Per-pixel mean of several clouds of the same view (cuts noise). A pixel is kept when it is valid
/// in at least min_valid_fraction of the clouds and its measurements agree within agree_tol_m of
/// their median depth; others count as missing. Throws facet::Error on an empty list or on clouds of
/// different sizes.
OrganizedCloud averageClouds(const std::vector<OrganizedCloud>& clouds, double min_valid_fraction = 0.5,
                             double agree_tol_m = 0.02);

/// Least-squares pinhole intrinsics of a cloud (u = fx x/z + cx, v = fy y/z + cy). Throws facet::Error
/// when too few points are valid or the cloud is not a pinhole projection (residual above 0.5 px).
sensor::PinholeCamera estimateIntrinsics(const OrganizedCloud& cloud);

}  // namespace facet::recon
