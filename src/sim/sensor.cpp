// The simulated ENSENSO N10 on top of the projector: visibility from the projection's flags (or from
// the sensor's own stereo, incidence and range model), border loss at depth jumps, z²-growing noise,
// speckles and dropouts.
#include "facet/sim/sensor.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <random>

#include "core/file_error.hpp"
#include "core/json_util.hpp"
#include "facet/core/error.hpp"
#include "facet/gpu/projector.hpp"

namespace facet::sim {

namespace {
constexpr double kDegToRad = std::numbers::pi / 180.0;

// Holes where the loss probability (0 at `start_rad`, 1 at `end_rad`) exceeds a smooth random
// field: coherent patches that grow towards grazing, as a real matcher's holes do. Own generator,
// so the noise draws after it stay what they were.
void softIncidenceHoles(std::vector<std::uint8_t>& keep, const std::vector<float>& incidence_rad, double start_rad,
                        double end_rad, double cell, int w, int h, std::uint64_t seed) {
  std::mt19937_64 field_rng(seed ^ 0x5DEECE66Dull);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int gw = static_cast<int>(std::ceil(w / cell)) + 2, gh = static_cast<int>(std::ceil(h / cell)) + 2;
  std::vector<double> grid(static_cast<std::size_t>(gw) * static_cast<std::size_t>(gh));
  for (auto& g : grid) g = unit(field_rng);
  auto node = [&](int gi, int gj) {
    return grid[static_cast<std::size_t>(gj) * static_cast<std::size_t>(gw) + static_cast<std::size_t>(gi)];
  };
  const double ramp_rad = std::max(1e-9, end_rad - start_rad);
  for (int j = 0; j < h; ++j) {
    for (int i = 0; i < w; ++i) {
      const std::size_t k = static_cast<std::size_t>(j) * static_cast<std::size_t>(w) + static_cast<std::size_t>(i);
      if (!keep[k] || incidence_rad[k] <= start_rad) continue;
      const double loss = std::min(1.0, (incidence_rad[k] - start_rad) / ramp_rad);
      const double x = i / cell, y = j / cell;
      const int gi = static_cast<int>(x), gj = static_cast<int>(y);
      const double fx = x - gi, fy = y - gj;
      const double field = (1 - fy) * ((1 - fx) * node(gi, gj) + fx * node(gi + 1, gj)) +
                           fy * ((1 - fx) * node(gi, gj + 1) + fx * node(gi + 1, gj + 1));
      if (field < loss) keep[k] = 0;
    }
  }
}

// Limits that flag nothing: the independent model reads only the depth and face buffers.
sensor::SensorLimits openLimits() {
  sensor::SensorLimits l;
  l.range_min_m = 0.0;
  l.range_max_m = 1e3;
  l.incidence_max_rad = std::numbers::pi / 2;
  l.stereo_check = false;
  l.min_face_pixels = 0;
  return l;
}

}  // namespace

std::string_view measurabilityName(Measurability m) { return m == Measurability::kIndependent ? "independent" : "phi"; }

void SimSensorParams::check() const {
  auto nonneg = [](double v, const char* name) {
    if (!(std::isfinite(v) && v >= 0))
      throw Error(fmt::format("simulated sensor: {} = {} must be finite and >= 0", name, v));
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
  if (!(speckle_fraction >= 0 && speckle_fraction <= 1))
    throw Error("simulated sensor: speckle_fraction must lie in [0, 1]");
  if (frames_averaged < 1) throw Error("simulated sensor: frames_averaged must be >= 1");
  if (border_px < 0 || dropout_blobs < 0) throw Error("simulated sensor: border_px and dropout_blobs must be >= 0");
  const IndependentMeasurability& m = independent;
  nonneg(m.stereo_tol_m, "independent.stereo_tol_m");
  nonneg(m.stereo_tol_per_m2, "independent.stereo_tol_per_m2");
  nonneg(m.range_sigma_m, "independent.range_sigma_m");
  if (!(m.incidence_full_deg >= 0 && m.incidence_full_deg < m.incidence_zero_deg && m.incidence_zero_deg <= 90))
    throw Error(
        fmt::format("simulated sensor: independent.incidence_full_deg = {} and incidence_zero_deg = {} must satisfy "
                    "0 <= full < zero <= 90",
                    m.incidence_full_deg, m.incidence_zero_deg));
  if (measurability == Measurability::kIndependent && (incidence_max_deg > 0 || incidence_ramp_deg > 0))
    throw Error(
        "simulated sensor: incidence_max_deg and incidence_ramp_deg shape phi's grazing limit; with measurability "
        "'independent' the sensor's own incidence loss (independent.incidence_full_deg, incidence_zero_deg) applies "
        "instead: leave them 0");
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
  }
  if (auto it = j.find("measurability"); it != j.end()) {
    const std::string name = it->is_string() ? it->get<std::string>() : it->dump();
    if (name == "phi")
      c.params.measurability = Measurability::kPhi;
    else if (name == "independent")
      c.params.measurability = Measurability::kIndependent;
    else
      throw Error(fmt::format("{}: 'measurability' {} is not one of \"phi\", \"independent\"", ctx,
                              it->is_string() ? "'" + name + "'" : name),
                  ErrorCode::kInvalidFile);
  }
  if (auto it = j.find("independent"); it != j.end()) {
    const std::string ictx = ctx + ": independent";
    json::expectKeys(
        *it, {"stereo_tol_m", "stereo_tol_per_m2", "incidence_full_deg", "incidence_zero_deg", "range_sigma_m"}, ictx);
    IndependentMeasurability& m = c.params.independent;
    m.stereo_tol_m = json::numberOr(*it, "stereo_tol_m", m.stereo_tol_m, ictx);
    m.stereo_tol_per_m2 = json::numberOr(*it, "stereo_tol_per_m2", m.stereo_tol_per_m2, ictx);
    m.incidence_full_deg = json::numberOr(*it, "incidence_full_deg", m.incidence_full_deg, ictx);
    m.incidence_zero_deg = json::numberOr(*it, "incidence_zero_deg", m.incidence_zero_deg, ictx);
    m.range_sigma_m = json::numberOr(*it, "range_sigma_m", m.range_sigma_m, ictx);
  }
  try {
    // A value out of range in the file makes it a bad file (kInvalidFile), as the header says.
    core::asFileError([&] { c.params.check(); });
  } catch (const Error& e) {
    throw e.withContext(ctx);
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
std::string SimulatedN10::deviceName() const { return impl_->projector->deviceName(); }

scene::Projection SimulatedN10::render(const brep::BRep& brep, const Eigen::Isometry3d& T_world_cam,
                                       const sensor::SensorLimits& limits) {
  const sensor::StereoCamera& cam = impl_->config.sensor.camera;
  return impl_->projector->project(brep, cam, T_world_cam, limits);
}

namespace {

// kIndependent: per pixel, from the pixel's own 3D point and its face's normal, whether the sensor
// measures it, before the border loss (stereo, range drawn per pixel, incidence beyond the zero
// point); `incidence_rad` gets every surface pixel's incidence for the soft loss after the border.
void keepByOwnModel(const scene::Projection& left, const scene::Projection& right, const brep::BRep& scene,
                    const Eigen::Isometry3d& T_world_cam, const sensor::StereoCamera& cam,
                    const sensor::SensorLimits& nominal, const IndependentMeasurability& m, std::uint64_t seed,
                    std::vector<std::uint8_t>& keep, std::vector<float>& incidence_rad) {
  const int w = left.width, h = left.height;
  const Eigen::Isometry3d T_right_left = cam.T_left_right.inverse();
  const sensor::PinholeCamera& K = cam.left;
  const sensor::PinholeCamera& Kr = cam.right;
  std::map<brep::FaceId, Eigen::Vector3d> normal_cam;  // face normals in the left camera frame
  for (const auto& f : scene.faces()) normal_cam[f.id] = T_world_cam.linear().transpose() * f.plane.normal;
  std::mt19937_64 range_rng(seed ^ 0x2545F4914F6CDD1Dull);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double zero_rad = m.incidence_zero_deg * kDegToRad;
  for (int j = 0; j < h; ++j) {
    for (int i = 0; i < w; ++i) {
      const std::size_t k = left.index(i, j);
      if (left.face_id[k] == brep::kNoFace) continue;
      const auto it = normal_cam.find(left.face_id[k]);
      if (it == normal_cam.end()) continue;
      // Ragged range edges: this pixel's own near and far limit.
      const double near_m = nominal.range_min_m + m.range_sigma_m * gauss(range_rng);
      const double far_m = nominal.range_max_m + m.range_sigma_m * gauss(range_rng);
      const double z = left.depth_m[k];
      const Eigen::Vector3d ray((i - K.cx) / K.fx, (j - K.cy) / K.fy, 1.0);
      const Eigen::Vector3d p_cam = z * ray;
      const Eigen::Vector3d& n_cam = it->second;
      const double a = std::acos(std::min(1.0, std::abs(ray.normalized().dot(n_cam))));
      incidence_rad[k] = static_cast<float>(a);
      if (z < near_m || z > far_m || a >= zero_rad) continue;
      // Stereo: the right camera must face the point and see it first.
      const Eigen::Vector3d p_right = T_right_left * p_cam;
      if (!(p_right.z() > 0) || (T_right_left.linear() * n_cam).dot(p_right) >= 0) continue;
      const double u = Kr.fx * p_right.x() / p_right.z() + Kr.cx, v = Kr.fy * p_right.y() / p_right.z() + Kr.cy;
      const double tol = m.stereo_tol_m + m.stereo_tol_per_m2 * p_right.z() * p_right.z();
      const int i0 = static_cast<int>(std::floor(u)), j0 = static_cast<int>(std::floor(v));
      bool seen = false;
      for (int jj = j0; jj <= j0 + 1 && !seen; ++jj) {
        for (int ii = i0; ii <= i0 + 1 && !seen; ++ii) {
          if (ii < 0 || jj < 0 || ii >= right.width || jj >= right.height) continue;
          const float zr = right.depth_m[right.index(ii, jj)];
          seen = std::isfinite(zr) && std::abs(static_cast<double>(zr) - p_right.z()) <= tol;
        }
      }
      if (seen) keep[k] = 1;
    }
  }
}

// The soft grazing loss after the border pass (softIncidenceHoles): whether there is one, and its ramp.
struct GrazingRamp {
  bool soft = false;
  double start_rad = 0, end_rad = 0;
};

// kPhi: what the projection flags measurable. Grazing loss stricter than the sensor's limit (a
// consumer camera): the projection already drops what lies beyond limits.incidence_max; here the
// matcher's own limit, whose hard part goes now (before the border pass); `incidence_rad` gets the
// kept pixels' incidence for the soft part, whose ramp is returned.
GrazingRamp keepByPhi(const scene::Projection& proj, const brep::BRep& scene, const Eigen::Isometry3d& T_world_cam,
                      const sensor::StereoCamera& cam, const SimSensorParams& p, const sensor::SensorLimits& limits,
                      std::vector<std::uint8_t>& keep, std::vector<float>& incidence_rad) {
  const int w = proj.width, h = proj.height;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  for (std::size_t k = 0; k < n; ++k) keep[k] = proj.face_id[k] != brep::kNoFace && proj.measurable(k) ? 1 : 0;
  const double inc_limit_rad = p.incidence_max_deg > 0
                                   ? std::min(p.incidence_max_deg * kDegToRad, limits.incidence_max_rad)
                                   : limits.incidence_max_rad;
  const double inc_ramp_start_rad = std::max(0.0, inc_limit_rad - p.incidence_ramp_deg * kDegToRad);
  const bool hard_grazing = p.incidence_max_deg > 0 && inc_limit_rad < limits.incidence_max_rad;
  const bool soft_grazing = p.incidence_ramp_deg > 0;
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
        const Eigen::Vector3d ray =
            Eigen::Vector3d((i - cam.left.cx) / cam.left.fx, (j - cam.left.cy) / cam.left.fy, 1.0).normalized();
        const double a = std::acos(std::min(1.0, std::abs(ray.dot(it->second))));
        incidence_rad[k] = static_cast<float>(a);
        if (hard_grazing && a > inc_limit_rad) keep[k] = 0;
      }
    }
  }
  return {soft_grazing, inc_ramp_start_rad, inc_limit_rad};
}

// Discontinuities: a pixel next to a depth jump or next to an unmeasured pixel that shows a surface
// (shadow, grazing) is where the matcher's window straddles two surfaces.
std::vector<std::uint8_t> discontinuities(const scene::Projection& proj, const SimSensorParams& p,
                                          const std::vector<std::uint8_t>& keep) {
  const int w = proj.width, h = proj.height;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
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
  return edge;
}

// The border loss: the edge pixels and border_px - 1 rings around them are not measured.
void loseBorder(const scene::Projection& proj, const SimSensorParams& p, const std::vector<std::uint8_t>& edge,
                std::vector<std::uint8_t>& keep) {
  const int w = proj.width, h = proj.height;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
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

// Dropouts: dropout_blobs round patches of missing pixels, their centres and radii drawn from `rng`.
void dropBlobs(const scene::Projection& proj, const SimSensorParams& p, std::mt19937_64& rng,
               std::vector<std::uint8_t>& keep) {
  const int w = proj.width, h = proj.height;
  std::uniform_real_distribution<double> uu(0.0, w), vv(0.0, h), rr(0.5, 1.5);
  for (int b = 0; b < p.dropout_blobs; ++b) {
    const double cu = uu(rng), cv = vv(rng), r = p.dropout_radius_px * rr(rng);
    for (int j = std::max(0, static_cast<int>(cv - r)); j <= std::min(h - 1, static_cast<int>(cv + r)); ++j) {
      for (int i = std::max(0, static_cast<int>(cu - r)); i <= std::min(w - 1, static_cast<int>(cu + r)); ++i) {
        if ((i - cu) * (i - cu) + (j - cv) * (j - cv) <= r * r) keep[proj.index(i, j)] = 0;
      }
    }
  }
}

// The cloud of the kept pixels (left camera frame, organised) and their true faces: each depth with
// z²-growing noise (averaged over frames_averaged) and speckles, drawn from `rng`.
void measure(const scene::Projection& proj, const sensor::StereoCamera& cam, const SimSensorParams& p,
             const std::vector<std::uint8_t>& keep, std::mt19937_64& rng, Capture& out) {
  const int w = proj.width, h = proj.height;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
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
}

}  // namespace

Capture SimulatedN10::capture(const brep::BRep& scene, const Eigen::Isometry3d& T_world_cam, std::uint64_t seed) {
  const auto t0 = std::chrono::steady_clock::now();
  const sensor::StereoCamera& cam = impl_->config.sensor.camera;
  const SimSensorParams& p = impl_->config.params;
  const bool own = p.measurability == Measurability::kIndependent;
  // kIndependent reads depth and face IDs only: nothing of φ's limits may decide what is measured.
  const scene::Projection proj = impl_->projector->project(scene, cam, T_world_cam, own ? openLimits() : impl_->limits);
  scene::Projection right;
  if (own) {
    const sensor::StereoCamera right_cam{cam.right, cam.right, cam.T_left_right};
    right = impl_->projector->project(scene, right_cam, T_world_cam * cam.T_left_right, openLimits());
  }
  const int w = proj.width, h = proj.height;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  Capture out;
  out.render_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  auto& keep = impl_->keep;
  keep.assign(n, 0);
  std::vector<float> incidence_rad;  // per pixel, only when a grazing loss is modelled

  // Grazing loss: the hard part comes before the border pass, so the holes lose a border like any
  // unmeasured surface; the soft part after it (below), so the ramp does not erode whole walls.
  GrazingRamp ramp;
  if (own) {
    incidence_rad.assign(n, 0.0f);
    keepByOwnModel(proj, right, scene, T_world_cam, cam, impl_->config.sensor.limits, p.independent, seed, keep,
                   incidence_rad);
    ramp = {true, p.independent.incidence_full_deg * kDegToRad, p.independent.incidence_zero_deg * kDegToRad};
  } else {
    ramp = keepByPhi(proj, scene, T_world_cam, cam, p, impl_->limits, keep, incidence_rad);
  }

  const std::vector<std::uint8_t> edge = discontinuities(proj, p, keep);
  if (p.border_px > 0) loseBorder(proj, p, edge, keep);

  if (ramp.soft)
    softIncidenceHoles(keep, incidence_rad, ramp.start_rad, ramp.end_rad, p.incidence_hole_cell_px, w, h, seed);

  std::mt19937_64 rng(seed);
  dropBlobs(proj, p, rng, keep);
  measure(proj, cam, p, keep, rng, out);
  return out;
}

}  // namespace facet::sim
