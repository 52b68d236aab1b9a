// Organized clouds: checks, depth images to clouds, averaging, intrinsics estimation.
#include "facet/recon/cloud.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "facet/core/error.hpp"

namespace facet::recon {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

void checkIntrinsics(const sensor::PinholeCamera& K, int width, int height, const char* what) {
  if (width <= 0 || height <= 0) throw Error(fmt::format("{}: image size {} x {} is empty", what, width, height));
  if (!(K.fx > 0) || !(K.fy > 0) || !std::isfinite(K.fx) || !std::isfinite(K.fy) || !std::isfinite(K.cx) ||
      !std::isfinite(K.cy)) {
    throw Error(fmt::format("{}: intrinsics need positive finite fx, fy and finite cx, cy (got fx={}, fy={})", what,
                            K.fx, K.fy));
  }
  if ((K.width != 0 || K.height != 0) && (K.width != width || K.height != height)) {
    throw Error(fmt::format("{}: depth image is {} x {} but the intrinsics are for {} x {}", what, width, height,
                            K.width, K.height));
  }
}

template <typename T, typename ToMetres>
OrganizedCloud fromDepth(std::span<const T> depth, int width, int height, const sensor::PinholeCamera& K,
                         const DepthLimits& limits, ToMetres to_m, const char* what) {
  checkIntrinsics(K, width, height, what);
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  if (depth.size() != n) {
    throw Error(fmt::format("{}: depth has {} values, width x height = {} x {} needs {}", what, depth.size(), width,
                            height, n));
  }
  OrganizedCloud cloud;
  cloud.width = width;
  cloud.height = height;
  cloud.points.assign(n, Eigen::Vector3f::Constant(kNaN));
  sensor::PinholeCamera k = K;
  k.width = width;
  k.height = height;
  cloud.intrinsics = k;
  std::size_t valid = 0;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + static_cast<std::size_t>(u);
      const double z = to_m(depth[i]);
      if (std::isnan(z) || z == 0.0) continue;
      if (z < 0.0 || !std::isfinite(z) || z > limits.depth_max_m) {
        throw Error(fmt::format("{}: absurd depth {:.4g} m at pixel ({}, {}) (allowed up to {} m)", what, z, u, v,
                                limits.depth_max_m));
      }
      if (z <= limits.depth_min_m) continue;
      cloud.points[i] = Eigen::Vector3f(static_cast<float>((u - K.cx) / K.fx * z),
                                        static_cast<float>((v - K.cy) / K.fy * z), static_cast<float>(z));
      ++valid;
    }
  }
  if (valid == 0) throw Error(fmt::format("{}: no pixel has a depth (all zero or NaN)", what));
  return cloud;
}

}  // namespace

std::size_t checkCloud(const OrganizedCloud& cloud, const DepthLimits& limits) {
  if (cloud.width <= 0 || cloud.height <= 0 || cloud.points.empty()) {
    throw Error(fmt::format("cloud is empty ({} x {}, {} points)", cloud.width, cloud.height, cloud.points.size()));
  }
  const std::size_t n = static_cast<std::size_t>(cloud.width) * static_cast<std::size_t>(cloud.height);
  if (cloud.points.size() != n) {
    throw Error(fmt::format("cloud size mismatch: {} points but width x height = {} x {} = {}", cloud.points.size(),
                            cloud.width, cloud.height, n));
  }
  if (cloud.height == 1 || cloud.width == 1) {
    throw Error(fmt::format("cloud is unorganized ({} x {}); reconstruction needs the image grid (width x height)",
                            cloud.width, cloud.height));
  }
  std::size_t valid = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!OrganizedCloud::valid(p)) continue;
    if (!(p.z() > limits.depth_min_m) || p.z() > limits.depth_max_m) {
      throw Error(fmt::format("cloud has an absurd point at pixel ({}, {}): z = {:.4g} m (allowed ({}, {}] m)",
                              i % static_cast<std::size_t>(cloud.width), i / static_cast<std::size_t>(cloud.width),
                              p.z(), limits.depth_min_m, limits.depth_max_m));
    }
    ++valid;
  }
  if (valid == 0) throw Error(fmt::format("cloud has no valid point (all {} are NaN)", n));
  return valid;
}

OrganizedCloud cloudFromDepth(std::span<const std::uint16_t> depth, int width, int height,
                              const sensor::PinholeCamera& K, double depth_scale_m, const DepthLimits& limits) {
  if (!(depth_scale_m > 0) || !std::isfinite(depth_scale_m)) {
    throw Error(fmt::format("depth_scale_m must be positive (metres per depth unit), got {}", depth_scale_m));
  }
  return fromDepth(
      depth, width, height, K, limits,
      [depth_scale_m](std::uint16_t d) { return static_cast<double>(d) * depth_scale_m; }, "depth image (16 bit)");
}

OrganizedCloud cloudFromDepth(std::span<const float> depth_m, int width, int height, const sensor::PinholeCamera& K,
                              const DepthLimits& limits) {
  return fromDepth(
      depth_m, width, height, K, limits, [](float d) { return static_cast<double>(d); }, "depth image (float, metres)");
}

OrganizedCloud averageClouds(const std::vector<OrganizedCloud>& clouds, double min_valid_fraction, double agree_tol_m) {
  if (clouds.empty()) throw Error("averageClouds: no clouds given");
  const OrganizedCloud& first = clouds.front();
  for (std::size_t c = 0; c < clouds.size(); ++c) {
    if (clouds[c].width != first.width || clouds[c].height != first.height ||
        clouds[c].points.size() != first.points.size()) {
      throw Error(fmt::format("averageClouds: cloud {} is {} x {} ({} points), cloud 0 is {} x {} ({} points)", c,
                              clouds[c].width, clouds[c].height, clouds[c].points.size(), first.width, first.height,
                              first.points.size()));
    }
  }
  OrganizedCloud out;
  out.width = first.width;
  out.height = first.height;
  out.intrinsics = first.intrinsics;
  out.points.assign(first.points.size(), Eigen::Vector3f::Constant(kNaN));
  const auto need = static_cast<std::size_t>(std::ceil(min_valid_fraction * static_cast<double>(clouds.size())));
  std::vector<float> zs;
  for (std::size_t i = 0; i < first.points.size(); ++i) {
    zs.clear();
    for (const auto& c : clouds) {
      if (OrganizedCloud::valid(c.points[i])) zs.push_back(c.points[i].z());
    }
    if (zs.empty() || zs.size() < std::max<std::size_t>(need, 1)) continue;
    std::nth_element(zs.begin(), zs.begin() + static_cast<std::ptrdiff_t>(zs.size() / 2), zs.end());
    const float median = zs[zs.size() / 2];
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    std::size_t n = 0;
    for (const auto& c : clouds) {
      const Eigen::Vector3f& p = c.points[i];
      if (OrganizedCloud::valid(p) && std::abs(p.z() - median) <= agree_tol_m) {
        sum += p.cast<double>();
        ++n;
      }
    }
    if (n >= std::max<std::size_t>(need, 1)) out.points[i] = (sum / static_cast<double>(n)).cast<float>();
  }
  return out;
}

void depthOf(const OrganizedCloud& cloud, std::vector<float>& depth_m) {
  depth_m.resize(cloud.points.size());
  for (std::size_t k = 0; k < cloud.points.size(); ++k) {
    const Eigen::Vector3f& p = cloud.points[k];
    depth_m[k] = OrganizedCloud::valid(p) ? p.z() : std::numeric_limits<float>::quiet_NaN();
  }
}

sensor::PinholeCamera estimateIntrinsics(const OrganizedCloud& cloud) {
  // u = fx * (x/z) + cx is linear in (fx, cx); same for v. Normal equations over a subsample.
  Eigen::Matrix2d Au = Eigen::Matrix2d::Zero(), Av = Eigen::Matrix2d::Zero();
  Eigen::Vector2d bu = Eigen::Vector2d::Zero(), bv = Eigen::Vector2d::Zero();
  std::size_t n = 0;
  const int step = 6;
  for (int v = 0; v < cloud.height; v += step) {
    for (int u = 0; u < cloud.width; u += step) {
      const Eigen::Vector3f& p = cloud.at(u, v);
      if (!OrganizedCloud::valid(p) || !(p.z() > 0)) continue;
      const double a = p.x() / p.z(), b = p.y() / p.z();
      Au += Eigen::Vector2d(a, 1) * Eigen::RowVector2d(a, 1);
      bu += Eigen::Vector2d(a, 1) * u;
      Av += Eigen::Vector2d(b, 1) * Eigen::RowVector2d(b, 1);
      bv += Eigen::Vector2d(b, 1) * v;
      ++n;
    }
  }
  if (n < 50) throw Error(fmt::format("cannot estimate intrinsics: only {} valid sample points", n));
  const Eigen::Vector2d su = Au.ldlt().solve(bu), sv = Av.ldlt().solve(bv);
  sensor::PinholeCamera K{
      .width = cloud.width, .height = cloud.height, .fx = su[0], .fy = sv[0], .cx = su[1], .cy = sv[1]};
  double err2 = 0.0;
  for (int v = 0; v < cloud.height; v += step) {
    for (int u = 0; u < cloud.width; u += step) {
      const Eigen::Vector3f& p = cloud.at(u, v);
      if (!OrganizedCloud::valid(p) || !(p.z() > 0)) continue;
      const double eu = K.fx * p.x() / p.z() + K.cx - u, ev = K.fy * p.y() / p.z() + K.cy - v;
      err2 += eu * eu + ev * ev;
    }
  }
  const double rms = std::sqrt(err2 / static_cast<double>(n));
  if (!(K.fx > 0) || !(K.fy > 0) || !(rms <= 0.5)) {
    throw Error(
        fmt::format("cloud is not a pinhole projection in the camera frame (fx={:.4g}, fy={:.4g}, residual "
                    "{:.3g} px); give the intrinsics",
                    K.fx, K.fy, rms));
  }
  return K;
}

}  // namespace facet::recon
