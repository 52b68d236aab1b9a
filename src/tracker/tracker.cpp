// SceneTracker: one view = projectPair → classify → update, transactional.
#include "facet/tracker/tracker.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <utility>

#include "facet/change/params_json.hpp"
#include "core/file_error.hpp"
#include "core/json_util.hpp"
#include "facet/brep/io.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/core/error.hpp"
#include "facet/recog/params_json.hpp"
#include "facet/recon/params_json.hpp"
#include "facet/registration/params_json.hpp"
#include "facet/update/params_json.hpp"

namespace facet {
namespace {

// The world model's BuildParams::planarity_tol_m, which every update keeps (it builds with
// world.params()): looser than the builder's default, for faces united from several views.
constexpr double kWorldPlanarityTol_m = 5e-3;

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// The working surface as a face, checked here by building it, so that a file naming a table that
// cannot be built (size 0, beyond ±10 km) is refused when it is read, with the file's name.
brep::FaceInput workingSurfaceFromJson(const nlohmann::json& j, const std::string& ctx) {
  json::expectKeys(j, {"size_m", "T_world_table"}, ctx);
  const auto& size = json::field(j, "size_m", ctx);
  if (!size.is_array() || size.size() != 2 || !size[0].is_number() || !size[1].is_number()) {
    throw Error(fmt::format("{}: 'size_m' must be [x, y] in metres", ctx));
  }
  const Eigen::Isometry3d T = j.contains("T_world_table") ? json::toPose(j["T_world_table"], ctx + ".T_world_table")
                                                          : Eigen::Isometry3d::Identity();
  brep::FaceInput table;
  table.working_surface = true;
  for (const auto& q : brep::shapes::rectangle(size[0].get<double>(), size[1].get<double>())) {
    table.outer.push_back(T * Eigen::Vector3d(q.x(), q.y(), 0.0));
  }
  table.plane = brep::Plane{T.linear().col(2), T.linear().col(2).dot(T.translation())};
  try {
    (void)brep::BRep::build({table});
  } catch (const Error& e) {
    throw e.withContext(fmt::format("{}: the working surface does not build", ctx));
  }
  return table;
}

}  // namespace

TrackerConfig TrackerConfig::fromFile(const std::filesystem::path& path) {
  return core::asFileError([&] {
    try {
      return fromJson(json::readFile(path), path.parent_path(), path.string());
    } catch (const nlohmann::json::exception& e) {
      throw Error(fmt::format("{}: {}", path.string(), e.what()), ErrorCode::kInvalidFile);
    }
  });
}

TrackerConfig TrackerConfig::fromJson(const nlohmann::json& j, const std::filesystem::path& base_dir,
                                      const std::string& ctx) {
  TrackerConfig c;
  if (!j.is_object()) throw Error(fmt::format("{}: a tracker configuration must be a JSON object", ctx));
  json::expectKeys(j,
                   {"comment", "sensor", "change", "update", "reconstruction", "working_surface", "cpu_projector",
                    "cpu_fallback", "recognize", "recognizer", "registration"},
                   ctx);
  if (auto it = j.find("sensor"); it != j.end()) {
    if (!it->is_string()) throw Error(fmt::format("{}: 'sensor' must name a sensor file", ctx));
    c.sensor = sensor::loadSensorConfig(base_dir / it->get<std::string>());
  }
  if (auto it = j.find("change"); it != j.end()) c.change = change::paramsFromJson(*it, ctx + ": change");
  if (auto it = j.find("update"); it != j.end()) c.update = update::paramsFromJson(*it, ctx + ": update");
  if (auto it = j.find("reconstruction"); it != j.end()) {
    c.reconstruction = recon::paramsFromJson(*it, ctx + ": reconstruction");
  }
  if (auto it = j.find("working_surface"); it != j.end())
    c.working_surface = workingSurfaceFromJson(*it, ctx + ": working_surface");
  const bool cpu = json::booleanOr(j, "cpu_projector", c.projector.backend == gpu::Backend::kCpu, ctx);
  c.projector.backend = cpu ? gpu::Backend::kCpu : gpu::Backend::kVulkan;
  c.projector.cpu_fallback = json::booleanOr(j, "cpu_fallback", c.projector.cpu_fallback, ctx);
  c.recognize = json::booleanOr(j, "recognize", c.recognize, ctx);
  if (auto it = j.find("recognizer"); it != j.end()) c.recognizer = recog::paramsFromJson(*it, ctx + ": recognizer");
  if (auto it = j.find("registration"); it != j.end())
    c.registration = registration::paramsFromJson(*it, ctx + ": registration");
  return c;
}

TrackerConfig TrackerConfig::forRecordedSequence() {
  TrackerConfig c;
  c.registration.max_translation_m = 0.08;
  c.registration.max_rotation_deg = 8.0;
  c.registration.prior_translation_m = 0.03;
  c.registration.prior_rotation_deg = 3.0;
  c.registration.verify_depth = true;
  c.change.phi.pose_sigma_k = 4.0;
  return c;
}

nlohmann::json StageTimings::toJson() const {
  return {
      {"reconstruct", reconstruct_ms}, {"register", register_ms},   {"project", project_ms}, {"classify", classify_ms},
      {"update", update_ms},           {"recognize", recognize_ms}, {"total", total_ms}};
}

nlohmann::json ViewReport::toJson() const {
  nlohmann::json j = changes.toJson();
  j["view"] = view;
  j["registration"] = registration.toJson();
  nlohmann::json deleted = nlohmann::json::array();
  for (const auto& d : update.deleted) {
    deleted.push_back({{"face", d.face},
                       {"rule", update::toString(d.rule)},
                       {"hypothesis", d.hypothesis ? nlohmann::json(*d.hypothesis) : nlohmann::json(nullptr)}});
  }
  j["deleted"] = deleted;
  j["merged"] = update.merged;
  j["inserted"] = update.inserted;
  j["dropped_hypotheses"] = update.dropped_hypotheses;
  j["world_faces"] = world_faces;
  j["current_faces"] = current_faces;
  if (depth_spread_m >= 0) j["depth_spread_m"] = depth_spread_m;
  if (depth_agree_corrected > 0 || depth_agree_reported > 0) {
    j["depth_check"] = {{"agree_corrected", depth_agree_corrected},
                        {"agree_reported", depth_agree_reported},
                        {"correction_dropped", correction_dropped}};
  }
  if (coverage >= 0) j["coverage"] = coverage;
  j["timings_ms"] = timings.toJson();
  j["recognitions"] = recog::recognitionsToJson(recognitions);
  return j;
}

struct SceneTracker::Impl {
  TrackerConfig config;
  brep::ObjectDatabase database;
  std::unique_ptr<gpu::Projector> projector;
  change::ChangeDetector detector;
  brep::BRep world;
  std::map<brep::FaceId, update::FaceHistory> history;
  std::uint32_t views = 0;
  scene::Projection world_projection, current_projection;  // kept: a view reuses their buffers
  brep::BRep current;                                      // the last view's B-Rep, as integrated
  std::optional<recon::TableConfig> table;                 // from working_surface, for integrate(cloud)
  bool reopen = false;                                     // the device was lost: open a new one first
  std::optional<recog::Recognizer> recognizer;             // the recogniser stage, when on
  std::vector<recog::Recognition> recognitions;            // its hypotheses after the last view
  std::uint32_t next_hypothesis = 1;
  std::vector<float> measured_depth;  // the view's measured depth (camera z per pixel), kept

  ViewReport integrate(const brep::BRep& reported, const recon::OrganizedCloud* cloud_cam,
                       const Eigen::Isometry3d& T_world_cam_reported, const std::vector<scene::Hypothesis>& hypotheses,
                       double time_s);
  // The cloud's depth per pixel of the sensor's camera grid, into measured_depth.
  void readMeasuredDepth(const recon::OrganizedCloud& cloud_cam);
  // The view moved by its registration's correction and projected with the world into
  // world_projection and current_projection (at the reported pose instead where the depth check drops
  // the correction, which `report` then says); returns the view as moved.
  brep::BRep projectView(const brep::BRep& reported, const recon::OrganizedCloud* cloud_cam,
                         const Eigen::Isometry3d& T_world_cam_reported, ViewReport& report);
  scene::Projection check_projection, check_current;  // φ(W) at the reported pose (verify_depth), kept
  std::vector<float> residuals;                       // scratch of depthSpread
  std::vector<std::uint32_t> spread_bins;             // scratch of depthSpread
  // The robust spread (1.4826 × the median absolute deviation from the median) of measured_depth -
  // φ(W)'s depth in `pw` over the pixels within 0.1 m, to 0.05 mm (from histograms: two nth_elements
  // over 300,000 residuals took 4 ms a view); -1 with fewer than 100 of them.
  double depthSpread(const scene::Projection& pw) {
    constexpr float kReach = 0.1f, kBin = 5e-5f;
    residuals.clear();
    for (std::size_t k = 0; k < measured_depth.size() && k < pw.depth_m.size(); ++k) {
      if (pw.face_id[k] == brep::kNoFace || !std::isfinite(measured_depth[k])) continue;
      const float r = measured_depth[k] - pw.depth_m[k];
      if (std::abs(r) <= kReach) residuals.push_back(r);
    }
    if (residuals.size() < 100) return -1.0;
    const auto bins = static_cast<std::size_t>(2.0f * kReach / kBin) + 2;
    // The value below which half of the histogram's counts lie, interpolated within its bin.
    const auto median = [&](float lo) {
      const std::uint64_t half = (residuals.size() + 1) / 2;
      std::uint64_t below = 0;
      for (std::size_t b = 0; b < bins; ++b) {
        if (below + spread_bins[b] >= half) {
          const double within = (static_cast<double>(half - below) - 0.5) / static_cast<double>(spread_bins[b]);
          return lo + kBin * (static_cast<double>(b) + within);
        }
        below += spread_bins[b];
      }
      return static_cast<double>(lo + kBin * static_cast<float>(bins));
    };
    // The histogram of the residuals (from -kReach) or of their distances from `centre` (from 0).
    const auto fill = [&](std::optional<float> centre) {
      spread_bins.assign(bins, 0);
      const float lo = centre ? 0.0f : -kReach;
      for (const float r : residuals) {
        const float x = centre ? std::abs(r - *centre) : r;
        ++spread_bins[std::min(bins - 1, static_cast<std::size_t>(std::max(0.0f, (x - lo) / kBin)))];
      }
    };
    fill(std::nullopt);
    const double mid = median(-kReach);
    fill(static_cast<float>(mid));
    return 1.4826 * median(0.0f);
  }
  // Pixels where measured_depth lies within δ(z) of the depth of φ(W) in `pw` (registration.verify_depth).
  std::uint32_t depthAgreement(const scene::Projection& pw) const {
    const double d0 = config.change.phi.depth_tol_m, k2 = config.change.phi.depth_tol_per_m2;
    std::uint32_t agree = 0;
    for (std::size_t k = 0; k < measured_depth.size() && k < pw.depth_m.size(); ++k) {
      if (pw.face_id[k] == brep::kNoFace || !std::isfinite(measured_depth[k])) continue;
      const double z = pw.depth_m[k];
      agree += std::abs(measured_depth[k] - z) <= d0 + k2 * z * z ? 1 : 0;
    }
    return agree;
  }

  // Opens the configured projector (gpu::makeProjector: Vulkan, the CPU reference, or Vulkan with the
  // CPU reference as its fallback).
  void openProjector(const char* who) {
    try {
      projector = gpu::makeProjector(config.projector);
    } catch (const Error& e) {
      throw e.withContext(who);
    }
    reopen = false;
  }

  Impl(TrackerConfig c, brep::ObjectDatabase db)
      : config(std::move(c)), database(std::move(db)), detector(config.change) {
    config.sensor.camera.check();
    config.sensor.limits.check();
    try {
      config.registration.check();
    } catch (const Error& e) {
      throw e.withContext("SceneTracker");
    }
    openProjector("SceneTracker");
    if (config.recognize) {
      try {
        recognizer.emplace(database, config.recognizer);
      } catch (const Error& e) {
        throw e.withContext("SceneTracker: the recogniser stage");
      }
    }
    if (config.working_surface) {
      brep::BuildParams params;
      params.snap_tol_m = config.update.snap_tol_m;
      params.planarity_tol_m = kWorldPlanarityTol_m;
      world = brep::BRep::build({*config.working_surface}, params);
      const brep::FaceInput& ws = *config.working_surface;
      table = recon::TableConfig{ws.plane ? *ws.plane : world.faces().front().plane, ws.outer};
    }
  }
};

SceneTracker::SceneTracker(TrackerConfig config, brep::ObjectDatabase database)
    : impl_(std::make_unique<Impl>(std::move(config), std::move(database))) {}
SceneTracker::~SceneTracker() = default;
SceneTracker::SceneTracker(SceneTracker&&) noexcept = default;
SceneTracker& SceneTracker::operator=(SceneTracker&&) noexcept = default;

ViewReport SceneTracker::integrate(const brep::BRep& current, const Eigen::Isometry3d& T_world_cam,
                                   const std::vector<scene::Hypothesis>& hypotheses, double time_s) {
  return impl_->integrate(current, nullptr, T_world_cam, hypotheses, time_s);
}

ViewReport SceneTracker::integrate(const brep::BRep& current, const recon::OrganizedCloud& cloud_cam,
                                   const Eigen::Isometry3d& T_world_cam,
                                   const std::vector<scene::Hypothesis>& hypotheses, double time_s) {
  return impl_->integrate(current, &cloud_cam, T_world_cam, hypotheses, time_s);
}

void SceneTracker::Impl::readMeasuredDepth(const recon::OrganizedCloud& cloud_cam) {
  const sensor::PinholeCamera& cam = config.sensor.camera.left;
  if (cloud_cam.width != cam.width || cloud_cam.height != cam.height ||
      cloud_cam.points.size() != static_cast<std::size_t>(cam.width) * static_cast<std::size_t>(cam.height)) {
    throw Error(fmt::format("integrate: the cloud is {} x {} ({} points), the sensor's camera {} x {}: its depth "
                            "cannot be read per pixel",
                            cloud_cam.width, cloud_cam.height, cloud_cam.points.size(), cam.width, cam.height),
                ErrorCode::kInvalidArgument);
  }
  recon::depthOf(cloud_cam, measured_depth);
}

brep::BRep SceneTracker::Impl::projectView(const brep::BRep& reported, const recon::OrganizedCloud* cloud_cam,
                                           const Eigen::Isometry3d& T_world_cam_reported, ViewReport& report) {
  Impl& s = *this;
  const auto& sensor = s.config.sensor;
  brep::BRep moved;
  try {
    if (s.reopen) s.openProjector("integrate: after the lost device");
    const auto projectAt = [&](const Eigen::Isometry3d& correction, const Eigen::Isometry3d& T) {
      moved = correction.matrix() == Eigen::Matrix4d::Identity() ? reported : reported.transformed(correction);
      s.projector->projectPair(s.world, moved, sensor.camera, T, sensor.limits, s.world_projection,
                               s.current_projection);
    };
    projectAt(report.registration.correction, report.registration.T_world_cam);
    // The correction checked against the measurement: kept only where the view's depth agrees with
    // the world's at the corrected pose at least as well as at the reported one.
    const bool corrected = report.registration.correction.matrix() != Eigen::Matrix4d::Identity();
    if (corrected && cloud_cam != nullptr && s.config.registration.verify_depth && !s.world.empty()) {
      static const brep::BRep kNoModel;
      s.projector->projectPair(s.world, kNoModel, sensor.camera, T_world_cam_reported, sensor.limits,
                               s.check_projection, s.check_current);
      report.depth_agree_corrected = s.depthAgreement(s.world_projection);
      report.depth_agree_reported = s.depthAgreement(s.check_projection);
      if (report.depth_agree_corrected < report.depth_agree_reported) {
        report.correction_dropped = true;
        report.registration.correction = Eigen::Isometry3d::Identity();
        report.registration.T_world_cam = T_world_cam_reported;
        report.registration.kept_reported = true;
        report.registration.translation_m = 0.0;  // what was applied: nothing
        report.registration.rotation_deg = 0.0;
        projectAt(Eigen::Isometry3d::Identity(), T_world_cam_reported);
      }
    }
  } catch (const Error& e) {
    if (s.projector->deviceLost()) {  // a lost device stays lost: the next view opens a new one
      s.reopen = true;
      throw e.withContext("integrate: projection failed (the Vulkan device was lost; the next view opens a new one)");
    }
    throw e.withContext("integrate: projection failed");
  }
  return moved;
}

ViewReport SceneTracker::Impl::integrate(const brep::BRep& reported, const recon::OrganizedCloud* cloud_cam,
                                         const Eigen::Isometry3d& T_world_cam_reported,
                                         const std::vector<scene::Hypothesis>& hypotheses, double time_s) {
  Impl& s = *this;
  const auto t0 = std::chrono::steady_clock::now();
  sensor::checkRigid(T_world_cam_reported, "integrate: T_world_cam");
  if (cloud_cam != nullptr) readMeasuredDepth(*cloud_cam);
  if (const auto violations = reported.validate(); !violations.empty()) {
    throw Error(fmt::format("integrate: the current B-Rep is invalid ({} violation(s); first: {})", violations.size(),
                            violations.front().message));
  }
  for (const auto& h : hypotheses) {
    if (s.database.find(h.model) == nullptr) {
      throw Error(
          fmt::format("integrate: hypothesis {} names model '{}', which the object database lacks", h.id, h.model));
    }
    sensor::checkRigid(h.T_world_model, "integrate: hypothesis pose");
  }
  ViewReport report;
  report.view = s.views + 1;
  // Registration: the view moved onto the world by the correction it needs (none when off).
  report.registration = registration::registerView(s.world, reported, T_world_cam_reported, s.config.registration);
  report.timings.register_ms = report.registration.ms;
  if (report.registration.refused) {
    throw Error(fmt::format("integrate: registration refused view {}: {}", report.view, *report.registration.refused),
                ErrorCode::kRefused);
  }
  const auto& sensor = s.config.sensor;
  const auto t_project = std::chrono::steady_clock::now();
  brep::BRep moved = s.projectView(reported, cloud_cam, T_world_cam_reported, report);
  const Eigen::Isometry3d T_world_cam = report.registration.T_world_cam;
  report.timings.project_ms = msSince(t_project);
  if (cloud_cam != nullptr) report.depth_spread_m = s.depthSpread(s.world_projection);
  const auto t1 = std::chrono::steady_clock::now();
  // How well the pose is known, for δ's widening (phi.pose_sigma_k; off by default): the registration's
  // 1σ where it ran and its correction stands, else the prior it starts from.
  if (report.registration.used && !report.correction_dropped) {
    s.detector.setPoseUncertainty(report.registration.sigma.tail<3>().norm(),
                                  report.registration.sigma.head<3>().norm(), sensor.camera.left.fx);
  } else {
    s.detector.setPoseUncertainty(s.config.registration.prior_translation_m,
                                  s.config.registration.prior_rotation_deg * std::numbers::pi / 180.0,
                                  sensor.camera.left.fx);
  }
  s.detector.classify(s.world, moved, s.world_projection, s.current_projection,
                      cloud_cam != nullptr ? std::span<const float>(s.measured_depth) : std::span<const float>(),
                      report.changes);
  report.timings.classify_ms = msSince(t1);
  const auto t2 = std::chrono::steady_clock::now();
  // Without hypotheses of the caller's, the recogniser stage's confirmed ones from the last view.
  std::vector<scene::Hypothesis> own;
  if (hypotheses.empty() && s.recognizer) {
    std::vector<recog::Recognition> confirmed;
    for (const auto& r : s.recognitions)
      if (r.views >= s.config.recognizer.confirm_views) confirmed.push_back(r);
    own = recog::hypothesesOf(confirmed);
  }
  // The history is committed with the world below: the recogniser after the update may still throw.
  std::map<brep::FaceId, update::FaceHistory> history_after = s.history;
  update::UpdateResult updated = update::updateWorld(s.world,
                                                     {.current = moved,
                                                      .changes = report.changes,
                                                      .hypotheses = hypotheses.empty() ? own : hypotheses,
                                                      .database = s.database,
                                                      .params = s.config.update,
                                                      .time_s = time_s},
                                                     history_after);
  report.timings.update_ms = msSince(t2);
  std::uint32_t next_id = s.next_hypothesis;
  if (s.recognizer) {
    const auto t3 = std::chrono::steady_clock::now();
    const recog::ViewEvidence view{
        &s.current_projection, sensor.camera.left, T_world_cam,
        cloud_cam != nullptr ? std::span<const float>(s.measured_depth) : std::span<const float>()};
    report.recognitions = s.recognizer->follow(s.recognitions, next_id, updated.world, std::nullopt, &view);
    report.timings.recognize_ms = msSince(t3);
  }
  // Commit: nothing above changed the tracker's state.
  s.world = std::move(updated.world);
  s.history = std::move(history_after);
  s.current = std::move(moved);
  if (s.recognizer) {
    s.recognitions = report.recognitions;
    s.next_hypothesis = next_id;
  }
  report.update = std::move(updated.report);
  s.views = report.view;
  report.world_faces = s.world.faces().size();
  report.current_faces = s.current.faces().size();
  report.timings.total_ms = msSince(t0);
  return report;
}

ViewReport SceneTracker::integrate(const recon::OrganizedCloud& cloud_cam, const Eigen::Isometry3d& T_world_cam,
                                   const std::vector<scene::Hypothesis>& hypotheses, double time_s) {
  const auto t0 = std::chrono::steady_clock::now();
  sensor::checkRigid(T_world_cam, "integrate: T_world_cam");
  recon::ReconstructResult reconstruction;
  try {
    reconstruction = recon::reconstruct(cloud_cam, impl_->config.reconstruction, impl_->table, T_world_cam);
  } catch (const Error& e) {
    throw e.withContext("integrate: reconstruction failed");
  }
  const double reconstruct_ms = msSince(t0);
  ViewReport report = impl_->integrate(reconstruction.brep, &cloud_cam, T_world_cam, hypotheses, time_s);
  report.timings.reconstruct_ms = reconstruct_ms;
  report.timings.total_ms += reconstruct_ms;
  report.coverage = reconstruction.coverage;
  return report;
}

const brep::BRep& SceneTracker::world() const { return impl_->world; }
const scene::Projection& SceneTracker::lastWorldProjection() const { return impl_->world_projection; }
const scene::Projection& SceneTracker::lastCurrentProjection() const { return impl_->current_projection; }
const brep::BRep& SceneTracker::lastCurrent() const { return impl_->current; }

void SceneTracker::setWorld(brep::BRep world) {
  if (const auto violations = world.validate(); !violations.empty()) {
    throw Error(fmt::format("setWorld: the world model is invalid: {}", violations.front().message));
  }
  impl_->world = std::move(world);
  impl_->history.clear();
  impl_->recognitions.clear();  // they were found in the old world
}

const TrackerConfig& SceneTracker::config() const { return impl_->config; }
std::uint32_t SceneTracker::views() const { return impl_->views; }
const std::vector<recog::Recognition>& SceneTracker::recognitions() const { return impl_->recognitions; }

std::string SceneTracker::projectorName() const { return impl_->projector->deviceName(); }

// ---- The state file ---------------------------------------------------------------------------

namespace {

constexpr const char* kStateFormat = "facet-tracker-state";
constexpr int kStateVersion = 1;

nlohmann::json sensorToJson(const sensor::SensorConfig& s) {
  const sensor::PinholeCamera& c = s.camera.left;
  const sensor::SensorLimits& l = s.limits;
  return {
      {"model", s.model},
      {"camera", {{"width", c.width}, {"height", c.height}, {"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy}}},
      {"baseline_m", s.camera.baseline_m()},
      {"limits",
       {{"range_min_m", l.range_min_m},
        {"range_max_m", l.range_max_m},
        {"incidence_max_rad", l.incidence_max_rad},
        {"stereo_check", l.stereo_check},
        {"stereo_depth_tol_m", l.stereo_depth_tol_m},
        {"min_face_pixels", l.min_face_pixels}}}};
}

nlohmann::json workingSurfaceToJson(const std::optional<brep::FaceInput>& ws) {
  if (!ws) return nullptr;
  nlohmann::json outer = nlohmann::json::array();
  for (const auto& q : ws->outer) outer.push_back(json::fromVector3(q));
  nlohmann::json j = {{"outer", outer}};
  if (ws->plane) j["plane"] = {{"normal", json::fromVector3(ws->plane->normal)}, {"offset_m", ws->plane->offset_m}};
  return j;
}

// 64-bit FNV-1a of a text, as 16 hex digits: the configuration's identity at a glance.
std::string fnv1a64(const std::string& text) {
  std::uint64_t h = 1469598103934665603ULL;
  for (const unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return fmt::format("{:016x}", h);
}

// The first place where two JSON values differ, as a dotted path ("change.phi.depth_tol_m"), from
// nlohmann's JSON Patch between them; "" when equal.
std::string firstDifference(const nlohmann::json& a, const nlohmann::json& b) {
  const nlohmann::json patch = nlohmann::json::diff(a, b);
  if (patch.empty()) return "";
  std::string path = patch.front().at("path").get<std::string>();
  if (!path.empty() && path.front() == '/') path.erase(0, 1);
  std::replace(path.begin(), path.end(), '/', '.');
  return path.empty() ? "(root)" : path;
}

nlohmann::json historyToJson(const std::map<brep::FaceId, update::FaceHistory>& history) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& [face, h] : history) {
    out.push_back({{"face", face},
                   {"last_validated_time_s", h.last_validated_time_s},
                   {"missed_views", h.missed_views},
                   {"inserted_with", h.inserted_with},
                   {"confirmed", h.confirmed},
                   {"orphaned", h.orphaned},
                   {"seen_nothing", h.seen_nothing}});
  }
  return out;
}

constexpr std::int64_t kU32Max = 0xFFFFFFFFLL;

double finiteNumber(const nlohmann::json& j, const char* key, const std::string& ctx) {
  const nlohmann::json& v = json::field(j, key, ctx);
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    throw Error(fmt::format("{}: '{}' must be a finite number", ctx, key));
  return v.get<double>();
}

bool boolean(const nlohmann::json& j, const char* key, const std::string& ctx) {
  const nlohmann::json& v = json::field(j, key, ctx);
  if (!v.is_boolean()) throw Error(fmt::format("{}: '{}' must be true or false", ctx, key));
  return v.get<bool>();
}

std::uint32_t u32(const nlohmann::json& j, const char* key, const std::string& ctx) {
  return static_cast<std::uint32_t>(
      json::integer(json::field(j, key, ctx), 0, kU32Max, fmt::format("{}: '{}'", ctx, key)));
}

std::map<brep::FaceId, update::FaceHistory> historyFromJson(const nlohmann::json& j, const brep::BRep& world,
                                                            const std::string& ctx) {
  if (!j.is_array()) throw Error(fmt::format("{}: 'history' must be an array", ctx));
  std::map<brep::FaceId, update::FaceHistory> out;
  for (std::size_t k = 0; k < j.size(); ++k) {
    const std::string c = fmt::format("{}: history[{}]", ctx, k);
    json::expectKeys(
        j[k],
        {"face", "last_validated_time_s", "missed_views", "inserted_with", "confirmed", "orphaned", "seen_nothing"}, c);
    const brep::FaceId face = u32(j[k], "face", c);
    if (world.findFace(face) == brep::kInvalid)
      throw Error(fmt::format("{}: 'face' {} is not a face of the state's world", c, face));
    update::FaceHistory h{.last_validated_time_s = finiteNumber(j[k], "last_validated_time_s", c),
                          .missed_views = u32(j[k], "missed_views", c),
                          .inserted_with = u32(j[k], "inserted_with", c),
                          .confirmed = boolean(j[k], "confirmed", c),
                          .orphaned = boolean(j[k], "orphaned", c),
                          .seen_nothing = boolean(j[k], "seen_nothing", c)};
    if (!out.emplace(face, h).second) throw Error(fmt::format("{}: face {} has a history twice", c, face));
  }
  return out;
}

std::vector<recog::Recognition> recognitionsFromJson(const nlohmann::json& j, const brep::ObjectDatabase& database,
                                                     const std::string& ctx) {
  if (!j.is_array()) throw Error(fmt::format("{}: 'recognitions' must be an array", ctx));
  std::vector<recog::Recognition> out;
  for (std::size_t k = 0; k < j.size(); ++k) {
    const std::string c = fmt::format("{}: recognitions[{}]", ctx, k);
    // recog::recognitionsToJson's entries: "score" is the coverage again, "details" the whole score.
    json::expectKeys(j[k], {"id", "model", "T_world_model", "views", "explained_faces", "score", "details"}, c);
    recog::Recognition r;
    r.hypothesis.id = u32(j[k], "id", c);
    const nlohmann::json& model = json::field(j[k], "model", c);
    if (!model.is_string()) throw Error(fmt::format("{}: 'model' must be a model's name", c));
    r.hypothesis.model = model.get<std::string>();
    if (database.find(r.hypothesis.model) == nullptr) {
      throw Error(fmt::format("{}: 'model' '{}' is not in the tracker's object database", c, r.hypothesis.model));
    }
    r.hypothesis.T_world_model = json::toPose(json::field(j[k], "T_world_model", c), c + ".T_world_model");
    r.views = static_cast<int>(json::integer(json::field(j[k], "views", c), 0, 1 << 30, c + ": 'views'"));
    const nlohmann::json& faces = json::field(j[k], "explained_faces", c);
    if (!faces.is_array()) throw Error(fmt::format("{}: 'explained_faces' must be an array of face IDs", c));
    for (const auto& f : faces)
      r.explained_faces.push_back(static_cast<brep::FaceId>(json::integer(f, 0, kU32Max, c + ": 'explained_faces'")));
    const std::string sc = c + ".details";
    const nlohmann::json& score = json::field(j[k], "details", c);
    json::expectKeys(score,
                     {"coverage", "explained_area_m2", "explained_model_faces", "violation", "see_through",
                      "seen_samples", "rms_m", "on_table"},
                     sc);
    r.score = {.coverage = finiteNumber(score, "coverage", sc),
               .explained_area_m2 = finiteNumber(score, "explained_area_m2", sc),
               .explained_model_faces = static_cast<int>(json::integer(json::field(score, "explained_model_faces", sc),
                                                                       0, 1 << 30, sc + ": 'explained_model_faces'")),
               .violation = finiteNumber(score, "violation", sc),
               .see_through = finiteNumber(score, "see_through", sc),
               .rms_m = finiteNumber(score, "rms_m", sc),
               .on_table = boolean(score, "on_table", sc)};
    // Absent from state files written before the view confirmed hypotheses (0: not confirmed).
    if (const auto it = score.find("seen_samples"); it != score.end())
      r.score.seen_samples = static_cast<int>(json::integer(*it, 0, 1 << 30, sc + ": 'seen_samples'"));
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace

std::string SceneTracker::stateConfigJson() const {
  const TrackerConfig& c = impl_->config;
  nlohmann::json j = {{"sensor", sensorToJson(c.sensor)},
                      {"change", change::paramsToJson(c.change)},
                      {"update", update::paramsToJson(c.update)},
                      {"reconstruction", recon::paramsToJson(c.reconstruction)},
                      {"registration", registration::paramsToJson(c.registration)},
                      {"recognize", c.recognize},
                      {"recognizer", recog::paramsToJson(c.recognizer)},
                      {"working_surface", workingSurfaceToJson(c.working_surface)},
                      {"objects", impl_->database.names()}};
  return j.dump();
}

std::string SceneTracker::stateJson() const {
  const Impl& s = *impl_;
  const std::string config = stateConfigJson();
  nlohmann::json j = {{"format", kStateFormat},
                      {"version", kStateVersion},
                      {"config_hash", fnv1a64(config)},
                      {"config", nlohmann::json::parse(config)},
                      {"views", s.views},
                      {"next_hypothesis", s.next_hypothesis},
                      {"world", nlohmann::json::parse(brep::toJson(s.world))},
                      {"history", historyToJson(s.history)},
                      {"recognitions", recog::recognitionsToJson(s.recognitions)}};
  return j.dump(1);
}

void SceneTracker::save(const std::filesystem::path& path) const { json::writeFileAtomic(path, stateJson() + "\n"); }

void SceneTracker::load(const std::filesystem::path& path) {
  core::asFileError([&] { loadState(path); });
}

void SceneTracker::loadState(const std::filesystem::path& path) {
  const std::string ctx = path.string();
  const nlohmann::json j = json::readFile(path);
  const auto format = j.is_object() ? j.find("format") : j.end();
  if (format == j.end() || *format != kStateFormat) {  // a world B-Rep file: a fresh history
    setWorld(brep::load(path));
    return;
  }
  Impl& s = *impl_;
  try {
    json::expectKeys(
        j,
        {"format", "version", "config_hash", "config", "views", "next_hypothesis", "world", "history", "recognitions"},
        ctx);
    if (json::integer(json::field(j, "version", ctx), 0, kU32Max, ctx + ": 'version'") != kStateVersion) {
      throw Error(fmt::format("{}: 'version' {} is not this facet's state version {}", ctx, j["version"].dump(),
                              kStateVersion));
    }
    const nlohmann::json mine = nlohmann::json::parse(stateConfigJson());
    const nlohmann::json& theirs = json::field(j, "config", ctx);
    if (const std::string d = firstDifference(theirs, mine); !d.empty()) {
      throw Error(
          fmt::format("{}: 'config.{}' differs from this tracker's configuration: the state was saved by a tracker "
                      "configured otherwise",
                      ctx, d));
    }
    const nlohmann::json& hash = json::field(j, "config_hash", ctx);
    if (!hash.is_string() || hash.get<std::string>() != fnv1a64(theirs.dump())) {
      throw Error(fmt::format("{}: 'config_hash' does not match 'config' (the file was changed or is corrupt)", ctx));
    }
    const std::uint32_t views = u32(j, "views", ctx);
    const std::uint32_t next_hypothesis = u32(j, "next_hypothesis", ctx);
    brep::BRep world;
    try {
      world = brep::fromJson(json::field(j, "world", ctx).dump());
    } catch (const Error& e) {
      throw e.withContext(fmt::format("{}: 'world'", ctx));
    }
    if (const auto violations = world.validate(); !violations.empty()) {
      throw Error(fmt::format("{}: 'world' is not a valid world model: {}", ctx, violations.front().message));
    }
    auto history = historyFromJson(json::field(j, "history", ctx), world, ctx);
    auto recognitions = recognitionsFromJson(json::field(j, "recognitions", ctx), s.database, ctx);
    for (const auto& r : recognitions) {
      if (r.hypothesis.id >= next_hypothesis) {
        throw Error(fmt::format("{}: 'next_hypothesis' {} is not above hypothesis {}'s ID", ctx, next_hypothesis,
                                r.hypothesis.id));
      }
    }
    // Commit: nothing above touched the tracker.
    s.world = std::move(world);
    s.history = std::move(history);
    s.recognitions = std::move(recognitions);
    s.next_hypothesis = next_hypothesis;
    s.views = views;
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: {}", ctx, e.what()), ErrorCode::kInvalidFile);
  }
}

}  // namespace facet
