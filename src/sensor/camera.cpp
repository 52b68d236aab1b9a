#include "facet/sensor/camera.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/json_util.hpp"
#include "facet/core/error.hpp"

namespace facet::sensor {

void PinholeCamera::check() const {
  if (width <= 0 || height <= 0) throw Error(fmt::format("camera: size {} x {} must be positive", width, height));
  if (width > 16384 || height > 16384) throw Error(fmt::format("camera: size {} x {} is too large", width, height));
  if (!(std::isfinite(fx) && fx > 0) || !(std::isfinite(fy) && fy > 0)) {
    throw Error(fmt::format("camera: focal lengths fx = {}, fy = {} must be positive", fx, fy));
  }
  if (!std::isfinite(cx) || !std::isfinite(cy)) throw Error("camera: principal point is not finite");
}

PinholeCamera PinholeCamera::scaled(double factor) const {
  if (!(factor > 0.0) || !std::isfinite(factor)) {
    throw Error(fmt::format("camera scale factor {} must be positive and finite", factor));
  }
  PinholeCamera c = *this;
  c.width = std::max(1, static_cast<int>(std::lround(width * factor)));
  c.height = std::max(1, static_cast<int>(std::lround(height * factor)));
  c.fx = fx * factor;
  c.fy = fy * factor;
  c.cx = (cx + 0.5) * factor - 0.5;  // pixel centres at integers: the image's edge -0.5 stays the edge
  c.cy = (cy + 0.5) * factor - 0.5;
  return c;
}

StereoCamera StereoCamera::scaled(double factor) const {
  StereoCamera s = *this;
  s.left = left.scaled(factor);
  s.right = right.scaled(factor);
  return s;
}

StereoCamera StereoCamera::rectified(const PinholeCamera& camera, double baseline_m) {
  StereoCamera s;
  s.left = camera;
  s.right = camera;
  s.T_left_right = Eigen::Isometry3d(Eigen::Translation3d(baseline_m, 0.0, 0.0));
  return s;
}

void StereoCamera::check() const {
  left.check();
  right.check();
  checkRigid(T_left_right, "camera: T_left_right");
  if (!(std::isfinite(baseline_m()) && baseline_m() > 0)) {
    throw Error(fmt::format("camera: baseline {} m must be positive", baseline_m()));
  }
}

void SensorLimits::check() const {
  if (!(range_min_m >= 0 && range_max_m > range_min_m && std::isfinite(range_max_m))) {
    throw Error(
        fmt::format("limits: depth range [{}, {}] m is not an interval of positive depths", range_min_m, range_max_m));
  }
  if (!(incidence_max_rad > 0 && incidence_max_rad <= std::numbers::pi / 2)) {
    throw Error(fmt::format("limits: incidence_max_rad = {} must be in (0, pi/2]", incidence_max_rad));
  }
  if (!(stereo_depth_tol_m > 0)) throw Error("limits: stereo_depth_tol_m must be positive");
  if (min_face_pixels < 0) throw Error("limits: min_face_pixels must not be negative");
}

void checkRigid(const Eigen::Isometry3d& T, const char* name) {
  const Eigen::Matrix3d R = T.linear();
  if (!T.matrix().allFinite() || !(R.transpose() * R).isIdentity(1e-6) || R.determinant() < 0 ||
      !T.matrix().row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1))) {
    throw Error(fmt::format("{} is not a rigid transform (rotation must be orthonormal with determinant +1)", name));
  }
}

Eigen::Isometry3d lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  if (std::abs(z.dot(up)) > 0.999) up = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x = z.cross(up).normalized();  // image right
  const Eigen::Vector3d y = z.cross(x);                // image down
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

SensorConfig nominalEnsensoN10() {
  SensorConfig c;
  c.model = "ENSENSO N10 (nominal)";
  // MT9V034 sensor (752 x 480, 6.0 um pixels) behind a 3.6 mm lens: f = 3.6 mm / 6.0 um = 600 px,
  // principal point at the image centre, 100 mm baseline. A test checks these against the file.
  c.camera =
      StereoCamera::rectified({.width = 752, .height = 480, .fx = 600.0, .fy = 600.0, .cx = 375.5, .cy = 239.5}, 0.100);
  return c;
}

SensorConfig loadSensorConfig(const std::filesystem::path& path) {
  const nlohmann::json j = json::readFile(path);
  const std::string ctx = path.string();
  SensorConfig c;
  try {
    c.model = j.value("model", std::string("unknown"));
    c.nominal = j.value("nominal", false);
    const auto& cam = json::field(j, "camera", ctx);
    c.camera.left.width = static_cast<int>(
        json::integer(json::field(cam, "width", ctx + ": camera"), 1, 1 << 16, ctx + ": camera.width"));
    c.camera.left.height = static_cast<int>(
        json::integer(json::field(cam, "height", ctx + ": camera"), 1, 1 << 16, ctx + ": camera.height"));
    c.camera.left.fx = json::field(cam, "fx", ctx + ": camera").get<double>();
    c.camera.left.fy = json::field(cam, "fy", ctx + ": camera").get<double>();
    c.camera.left.cx = json::field(cam, "cx", ctx + ": camera").get<double>();
    c.camera.left.cy = json::field(cam, "cy", ctx + ": camera").get<double>();
    const double baseline_m = json::field(j, "baseline_m", ctx).get<double>();
    if (!std::isfinite(baseline_m)) throw Error(fmt::format("{}: baseline_m is not finite", ctx));
    c.camera = StereoCamera::rectified(c.camera.left, baseline_m);
    if (auto it = j.find("limits"); it != j.end()) {
      const auto& l = *it;
      c.limits.range_min_m = l.value("range_min_m", c.limits.range_min_m);
      c.limits.range_max_m = l.value("range_max_m", c.limits.range_max_m);
      c.limits.incidence_max_rad = l.value("incidence_max_deg", c.limits.incidence_max_rad * 180.0 / std::numbers::pi) *
                                   std::numbers::pi / 180.0;
      c.limits.stereo_check = l.value("stereo_check", c.limits.stereo_check);
      c.limits.stereo_depth_tol_m = l.value("stereo_depth_tol_m", c.limits.stereo_depth_tol_m);
      if (l.contains("min_face_pixels")) {
        c.limits.min_face_pixels = static_cast<decltype(c.limits.min_face_pixels)>(
            json::integer(l["min_face_pixels"], 0, 1 << 30, ctx + ": limits.min_face_pixels"));
      }
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: {}", ctx, e.what()));
  }
  try {
    c.camera.check();
    c.limits.check();
  } catch (const Error& e) {
    throw e.withContext(ctx);
  }
  return c;
}

}  // namespace facet::sensor
