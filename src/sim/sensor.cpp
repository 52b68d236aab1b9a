// The simulated ENSENSO N10 on top of the projector: visibility from the projection's flags, border
// loss at depth jumps, z²-growing noise, speckles and dropouts.
#include "facet/sim/sensor.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <random>

#include "core/json_util.hpp"
#include "facet/core/error.hpp"
#include "facet/gpu/projector.hpp"

namespace facet::sim {

namespace {
constexpr double kDegToRad = std::numbers::pi / 180.0;
}  // namespace

void SimSensorParams::check() const {
  auto nonneg = [](double v, const char* name) {
    if (!(std::isfinite(v) && v >= 0)) throw Error(fmt::format("simulated sensor: {} = {} must be finite and >= 0", name, v));
  };
  nonneg(depth_sigma_min_m, "depth_sigma_min_m");
  nonneg(depth_sigma_k_per_m2, "depth_sigma_k_per_m2");
  nonneg(discontinuity_m, "discontinuity_m");
  nonneg(discontinuity_per_m2, "discontinuity_per_m2");
  nonneg(speckle_offset_max_m, "speckle_offset_max_m");
  nonneg(dropout_radius_px, "dropout_radius_px");
  nonneg(incidence_max_deg, "incidence_max_deg");
  nonneg(incidence_ramp_deg, "incidence_ramp_deg");
  if (!(incidence_max_deg <= 90)) throw Error("simulated sensor: incidence_max_deg must lie in [0, 90]");
  if (!(std::isfinite(incidence_hole_cell_px) && incidence_hole_cell_px >= 1))
    throw Error("simulated sensor: incidence_hole_cell_px must be >= 1");
  if (!(speckle_fraction >= 0 && speckle_fraction <= 1)) throw Error("simulated sensor: speckle_fraction must lie in [0, 1]");
  if (frames_averaged < 1) throw Error("simulated sensor: frames_averaged must be >= 1");
  if (border_px < 0 || dropout_blobs < 0) throw Error("simulated sensor: border_px and dropout_blobs must be >= 0");
}

SimSensorConfig nominalSimSensor() { return {sensor::nominalEnsensoN10(), {}}; }

SimSensorConfig loadSimSensorConfig(const std::filesystem::path& path) {
  const nlohmann::json j = json::readFile(path);
  const std::string ctx = path.string();
  SimSensorConfig c = nominalSimSensor();
  c.name = path.stem().string();
  if (auto it = j.find("name"); it != j.end()) {
    if (!it->is_string()) throw Error(fmt::format("{}: 'name' must be a string", ctx));
    c.name = it->get<std::string>();
  }
  if (auto it = j.find("sensor"); it != j.end()) {
    if (!it->is_string()) throw Error(fmt::format("{}: 'sensor' must be a file name (e.g. \"ensenso_n10.json\")", ctx));
    c.sensor = sensor::loadSensorConfig(path.parent_path() / it->get<std::string>());
  }
  if (auto it = j.find("noise"); it != j.end()) {
    SimSensorParams& p = c.params;
    try {
      p.depth_sigma_min_m = it->value("depth_sigma_min_m", p.depth_sigma_min_m);
      p.depth_sigma_k_per_m2 = it->value("depth_sigma_k_per_m2", p.depth_sigma_k_per_m2);
      p.frames_averaged = it->value("frames_averaged", p.frames_averaged);
      p.border_px = it->value("border_px", p.border_px);
      p.discontinuity_m = it->value("discontinuity_m", p.discontinuity_m);
      p.discontinuity_per_m2 = it->value("discontinuity_per_m2", p.discontinuity_per_m2);
      p.speckle_fraction = it->value("speckle_fraction", p.speckle_fraction);
      p.speckle_offset_max_m = it->value("speckle_offset_max_m", p.speckle_offset_max_m);
      p.dropout_blobs = it->value("dropout_blobs", p.dropout_blobs);
      p.dropout_radius_px = it->value("dropout_radius_px", p.dropout_radius_px);
      p.incidence_max_deg = it->value("incidence_max_deg", p.incidence_max_deg);
      p.incidence_ramp_deg = it->value("incidence_ramp_deg", p.incidence_ramp_deg);
      p.incidence_hole_cell_px = it->value("incidence_hole_cell_px", p.incidence_hole_cell_px);
    } catch (const nlohmann::json::exception& e) {
      throw Error(fmt::format("{}: noise: {}", ctx, e.what()));
    }
    try {
      p.check();
    } catch (const Error& e) {
      throw Error(fmt::format("{}: {}", ctx, e.what()));
    }
  }
  return c;
}

struct SimulatedN10::Impl {
  SimSensorConfig config;
  std::unique_ptr<gpu::Projector> projector;
  sensor::SensorLimits limits;  // the sensor's, without the classifier's minimum face size
  std::vector<std::uint8_t> keep;
};

SimulatedN10::SimulatedN10(SimSensorConfig config, const gpu::ProjectorOptions& projector)
    : impl_(std::make_unique<Impl>()) {
  config.sensor.camera.check();
  config.params.check();
  impl_->config = std::move(config);
  impl_->limits = impl_->config.sensor.limits;
  impl_->limits.min_face_pixels = 0;
  impl_->limits.stereo_check = true;
  impl_->projector = gpu::makeProjector(projector);
}
SimulatedN10::~SimulatedN10() = default;
SimulatedN10::SimulatedN10(SimulatedN10&&) noexcept = default;
SimulatedN10& SimulatedN10::operator=(SimulatedN10&&) noexcept = default;

const SimSensorConfig& SimulatedN10::config() const { return impl_->config; }
std::string SimulatedN10::deviceName() const {
  return impl_->projector->deviceName();
}

gpu::Projection SimulatedN10::render(const brep::BRep& brep, const Eigen::Isometry3d& T_world_cam,
                                    const sensor::SensorLimits& limits) {
  const sensor::StereoCamera& cam = impl_->config.sensor.camera;
  return impl_->projector->project(brep, cam, T_world_cam, limits);
}

Capture SimulatedN10::capture(const brep::BRep& scene, const Eigen::Isometry3d& T_world_cam, std::uint64_t seed) {
  const auto t0 = std::chrono::steady_clock::now();
  const sensor::StereoCamera& cam = impl_->config.sensor.camera;
  const SimSensorParams& p = impl_->config.params;
  const gpu::Projection proj = impl_->projector->project(scene, cam, T_world_cam, impl_->limits);
  const int w = proj.width, h = proj.height;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  Capture out;
  out.render_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  auto& keep = impl_->keep;
  keep.assign(n, 0);
  for (std::size_t k = 0; k < n; ++k) keep[k] = proj.face_id[k] != brep::kNoFace && proj.measurable(k) ? 1 : 0;

  // Grazing loss stricter than the sensor's limit (a consumer camera): the projection already drops
  // what lies beyond limits.incidence_max; here the matcher's own limit. The hard part comes before
  // the border pass, so the holes lose a border like any unmeasured surface; the soft part after it
  // (below), so the ramp does not erode whole walls.
  const double inc_limit_rad = p.incidence_max_deg > 0 ? std::min(p.incidence_max_deg * kDegToRad, impl_->limits.incidence_max_rad)
                                                       : impl_->limits.incidence_max_rad;
  const double inc_ramp_start_rad = std::max(0.0, inc_limit_rad - p.incidence_ramp_deg * kDegToRad);
  const bool hard_grazing = p.incidence_max_deg > 0 && inc_limit_rad < impl_->limits.incidence_max_rad;
  const bool soft_grazing = p.incidence_ramp_deg > 0;
  std::vector<float> incidence_rad;  // per pixel, only when a grazing loss is modelled
  if (hard_grazing || soft_grazing) {
    std::map<brep::FaceId, Eigen::Vector3d> normal_cam;  // face normals in the camera frame
    for (const auto& f : scene.faces()) normal_cam[f.id] = T_world_cam.linear().transpose() * f.plane.normal;
    incidence_rad.assign(n, 0.0f);
    for (int j = 0; j < h; ++j) {
      for (int i = 0; i < w; ++i) {
        const std::size_t k = proj.index(i, j);
        if (!keep[k]) continue;
        const auto it = normal_cam.find(proj.face_id[k]);
        if (it == normal_cam.end()) continue;
        const Eigen::Vector3d ray = Eigen::Vector3d((i - cam.left.cx) / cam.left.fx, (j - cam.left.cy) / cam.left.fy, 1.0).normalized();
        const double a = std::acos(std::min(1.0, std::abs(ray.dot(it->second))));
        incidence_rad[k] = static_cast<float>(a);
        if (hard_grazing && a > inc_limit_rad) keep[k] = 0;
      }
    }
  }

  // Discontinuities: a pixel next to a depth jump or next to an unmeasured pixel that shows a surface
  // (shadow, grazing) is where the matcher's window straddles two surfaces.
  std::vector<std::uint8_t> edge(n, 0);
  for (int j = 0; j < h; ++j) {
    for (int i = 0; i < w; ++i) {
      const std::size_t k = proj.index(i, j);
      if (!keep[k]) continue;
      const float z = proj.depth_m[k];
      const double tol = p.discontinuity_m + p.discontinuity_per_m2 * static_cast<double>(z) * static_cast<double>(z);
      const int di[4] = {1, -1, 0, 0}, dj[4] = {0, 0, 1, -1};
      for (int d = 0; d < 4; ++d) {
        const int ii = i + di[d], jj = j + dj[d];
        if (ii < 0 || jj < 0 || ii >= w || jj >= h) continue;
        const std::size_t kk = proj.index(ii, jj);
        const bool surface = proj.face_id[kk] != brep::kNoFace;
        if ((surface && !keep[kk]) || (surface && std::abs(static_cast<double>(proj.depth_m[kk] - z)) > tol) ||
            (!surface && proj.face_id[k] != brep::kNoFace)) {
          edge[k] = 1;
          break;
        }
      }
    }
  }
  if (p.border_px > 0) {
    // Grow the edge mask by border_px - 1 (the edge pixels themselves are the first ring).
    std::vector<std::uint8_t> grown = edge;
    for (int r = 1; r < p.border_px; ++r) {
      std::vector<std::uint8_t> next = grown;
      for (int j = 0; j < h; ++j) {
        for (int i = 0; i < w; ++i) {
          if (!grown[proj.index(i, j)]) continue;
          if (i > 0) next[proj.index(i - 1, j)] = 1;
          if (i + 1 < w) next[proj.index(i + 1, j)] = 1;
          if (j > 0) next[proj.index(i, j - 1)] = 1;
          if (j + 1 < h) next[proj.index(i, j + 1)] = 1;
        }
      }
      grown.swap(next);
    }
    for (std::size_t k = 0; k < n; ++k) keep[k] = keep[k] && !grown[k];
  }

  if (soft_grazing) {
    // Holes where the loss probability (0 at the ramp's start, 1 at the limit) exceeds a smooth
    // random field: coherent patches that grow towards grazing, as a consumer camera's holes do.
    // Own generator, so the N10's draws below stay what they were.
    std::mt19937_64 field_rng(seed ^ 0x5DEECE66Dull);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const double cell = p.incidence_hole_cell_px;
    const int gw = static_cast<int>(std::ceil(w / cell)) + 2, gh = static_cast<int>(std::ceil(h / cell)) + 2;
    std::vector<double> grid(static_cast<std::size_t>(gw) * static_cast<std::size_t>(gh));
    for (auto& g : grid) g = unit(field_rng);
    auto node = [&](int gi, int gj) { return grid[static_cast<std::size_t>(gj) * static_cast<std::size_t>(gw) + static_cast<std::size_t>(gi)]; };
    const double ramp_rad = std::max(1e-9, inc_limit_rad - inc_ramp_start_rad);
    for (int j = 0; j < h; ++j) {
      for (int i = 0; i < w; ++i) {
        const std::size_t k = proj.index(i, j);
        if (!keep[k] || incidence_rad[k] <= inc_ramp_start_rad) continue;
        const double loss = std::min(1.0, (incidence_rad[k] - inc_ramp_start_rad) / ramp_rad);
        const double x = i / cell, y = j / cell;
        const int gi = static_cast<int>(x), gj = static_cast<int>(y);
        const double fx = x - gi, fy = y - gj;
        const double field = (1 - fy) * ((1 - fx) * node(gi, gj) + fx * node(gi + 1, gj)) +
                             fy * ((1 - fx) * node(gi, gj + 1) + fx * node(gi + 1, gj + 1));
        if (field < loss) keep[k] = 0;
      }
    }
  }

  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uu(0.0, w), vv(0.0, h), rr(0.5, 1.5);
  for (int b = 0; b < p.dropout_blobs; ++b) {
    const double cu = uu(rng), cv = vv(rng), r = p.dropout_radius_px * rr(rng);
    for (int j = std::max(0, static_cast<int>(cv - r)); j <= std::min(h - 1, static_cast<int>(cv + r)); ++j) {
      for (int i = std::max(0, static_cast<int>(cu - r)); i <= std::min(w - 1, static_cast<int>(cu + r)); ++i) {
        if ((i - cu) * (i - cu) + (j - cv) * (j - cv) <= r * r) keep[proj.index(i, j)] = 0;
      }
    }
  }

  recon::OrganizedCloud& cloud = out.cloud;
  cloud.width = w;
  cloud.height = h;
  cloud.intrinsics = cam.left;
  cloud.intrinsics->width = w;
  cloud.intrinsics->height = h;
  cloud.points.assign(n, Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
  out.truth.assign(n, brep::kNoFace);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double averaging = 1.0 / std::sqrt(static_cast<double>(p.frames_averaged));
  for (int j = 0; j < h; ++j) {
    for (int i = 0; i < w; ++i) {
      const std::size_t k = proj.index(i, j);
      if (!keep[k]) continue;
      const double z0 = proj.depth_m[k];
      double z = z0 + (p.depth_sigma_min_m + p.depth_sigma_k_per_m2 * z0 * z0) * averaging * gauss(rng);
      if (p.speckle_fraction > 0 && unit(rng) < p.speckle_fraction) {
        z += (2.0 * unit(rng) - 1.0) * p.speckle_offset_max_m;
        ++out.speckles;
      }
      if (!(z > 0)) continue;
      const Eigen::Vector3d ray((i - cam.left.cx) / cam.left.fx, (j - cam.left.cy) / cam.left.fy, 1.0);
      cloud.points[k] = (z * ray).cast<float>();
      out.truth[k] = proj.face_id[k];
      ++out.measured;
    }
  }
  return out;
}

}  // namespace facet::sim
