// SceneTracker: one view = projectPair → classify → update, transactional.
#include "facet/tracker/tracker.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <utility>

#include "change/params_json.hpp"
#include "core/json_util.hpp"
#include "facet/brep/io.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/core/error.hpp"
#include "recon/params_json.hpp"
#include "registration/params_json.hpp"
#include "update/params_json.hpp"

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
    throw Error(fmt::format("{}: the working surface does not build: {}", ctx, e.what()));
  }
  return table;
}

}  // namespace

TrackerConfig TrackerConfig::fromFile(const std::filesystem::path& path) {
  const std::string ctx = path.string();
  TrackerConfig c;
  try {
    const nlohmann::json j = json::readFile(path);
    json::expectKeys(j, {"sensor", "change", "update", "reconstruction", "working_surface", "cpu_projector", "cpu_fallback", "recognize",
                      "registration"},
                     ctx);
    if (auto it = j.find("sensor"); it != j.end()) {
      if (!it->is_string()) throw Error(fmt::format("{}: 'sensor' must name a sensor file", ctx));
      c.sensor = sensor::loadSensorConfig(path.parent_path() / it->get<std::string>());
    }
    if (auto it = j.find("change"); it != j.end()) c.change = change::paramsFromJson(*it, ctx + ": change");
    if (auto it = j.find("update"); it != j.end()) c.update = update::paramsFromJson(*it, ctx + ": update");
    if (auto it = j.find("reconstruction"); it != j.end()) {
      c.reconstruction = recon::paramsFromJson(*it, ctx + ": reconstruction");
    }
    if (auto it = j.find("working_surface"); it != j.end()) c.working_surface = workingSurfaceFromJson(*it, ctx + ": working_surface");
    const bool cpu = json::booleanOr(j, "cpu_projector", c.projector.backend == gpu::Backend::kCpu, ctx);
    c.projector.backend = cpu ? gpu::Backend::kCpu : gpu::Backend::kVulkan;
    c.projector.cpu_fallback = json::booleanOr(j, "cpu_fallback", c.projector.cpu_fallback, ctx);
    c.recognize = json::booleanOr(j, "recognize", c.recognize, ctx);
    if (auto it = j.find("registration"); it != j.end()) c.registration = registration::paramsFromJson(*it, ctx + ": registration");
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: {}", ctx, e.what()), ErrorCode::kInvalidFile);
  } catch (const Error& e) {  // also the sensor file's and json_util's, whatever their code
    throw Error(e.what(), ErrorCode::kInvalidFile);
  }
  return c;
}

std::string ViewReport::toJson() const {
  nlohmann::json j = nlohmann::json::parse(changes.toJson());
  j["view"] = view;
  j["registration"] = nlohmann::json::parse(registration.toJson());
  nlohmann::json deleted = nlohmann::json::array();
  for (const auto& d : update.deleted) {
    deleted.push_back({{"face", d.face}, {"rule", update::toString(d.rule)},
                       {"hypothesis", d.hypothesis ? nlohmann::json(*d.hypothesis) : nlohmann::json(nullptr)}});
  }
  j["deleted"] = deleted;
  j["merged"] = update.merged;
  j["inserted"] = update.inserted;
  j["dropped_hypotheses"] = update.dropped_hypotheses;
  j["world_faces"] = world_faces;
  j["timings_ms"] = {{"reconstruct", timings.reconstruct_ms},
                     {"register", timings.register_ms},
                     {"project", timings.project_ms},
                     {"classify", timings.classify_ms},
                     {"update", timings.update_ms},
                     {"recognize", timings.recognize_ms},
                     {"total", timings.total_ms}};
  j["recognitions"] = nlohmann::json::parse(recog::recognitionsToJson(recognitions));
  return j.dump(1);
}

struct SceneTracker::Impl {
  TrackerConfig config;
  brep::ObjectDatabase database;
  std::unique_ptr<gpu::Projector> projector;
  change::ChangeDetector detector;
  brep::BRep world;
  std::map<brep::FaceId, update::FaceHistory> history;
  std::uint32_t views = 0;
  gpu::Projection world_projection, current_projection;  // kept: a view reuses their buffers
  brep::BRep current;                                     // the last view's B-Rep, as integrated
  std::optional<recon::TableConfig> table;                // from working_surface, for integrate(cloud)
  bool reopen = false;                                    // the device was lost: open a new one first
  std::optional<recog::Recognizer> recognizer;            // the recogniser stage, when on
  std::vector<recog::Recognition> recognitions;           // its hypotheses after the last view
  std::uint32_t next_hypothesis = 1;
  std::vector<float> measured_depth;  // the view's measured depth (camera z per pixel), kept

  ViewReport integrate(const brep::BRep& reported, const recon::OrganizedCloud* cloud_cam,
                       const Eigen::Isometry3d& T_world_cam_reported, const std::vector<update::Hypothesis>& hypotheses,
                       double time_s);
  // The cloud's depth per pixel of the sensor's camera grid, into measured_depth.
  void readMeasuredDepth(const recon::OrganizedCloud& cloud_cam);

  // Opens the configured projector (gpu::makeProjector: Vulkan, the CPU reference, or Vulkan with the
  // CPU reference as its fallback).
  void openProjector(const char* who) {
    try {
      projector = gpu::makeProjector(config.projector);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: {}", who, e.what()), e.code(), e.where());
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
      throw Error(fmt::format("SceneTracker: {}", e.what()), e.code());
    }
    openProjector("SceneTracker");
    if (config.recognize) {
      try {
        recognizer.emplace(database, config.recognizer);
      } catch (const Error& e) {
        throw Error(fmt::format("SceneTracker: the recogniser stage: {}", e.what()), e.code(), e.where());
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
                                   const std::vector<update::Hypothesis>& hypotheses, double time_s) {
  return impl_->integrate(current, nullptr, T_world_cam, hypotheses, time_s);
}

ViewReport SceneTracker::integrate(const brep::BRep& current, const recon::OrganizedCloud& cloud_cam,
                                   const Eigen::Isometry3d& T_world_cam,
                                   const std::vector<update::Hypothesis>& hypotheses, double time_s) {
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

ViewReport SceneTracker::Impl::integrate(const brep::BRep& reported, const recon::OrganizedCloud* cloud_cam,
                                         const Eigen::Isometry3d& T_world_cam_reported,
                                         const std::vector<update::Hypothesis>& hypotheses, double time_s) {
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
      throw Error(fmt::format("integrate: hypothesis {} names model '{}', which the object database lacks", h.id, h.model));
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
  const bool corrected = report.registration.correction.matrix() != Eigen::Matrix4d::Identity();
  brep::BRep moved = corrected ? reported.transformed(report.registration.correction) : reported;
  const Eigen::Isometry3d T_world_cam = report.registration.T_world_cam;
  const auto& sensor = s.config.sensor;
  const auto t_project = std::chrono::steady_clock::now();
  try {
    if (s.reopen) s.openProjector("integrate: after the lost device");
    s.projector->projectPair(s.world, moved, sensor.camera, T_world_cam, sensor.limits, s.world_projection,
                             s.current_projection);
  } catch (const Error& e) {
    std::string what = fmt::format("integrate: projection failed: {}", e.what());
    if (s.projector->deviceLost()) {  // a lost device stays lost: the next view opens a new one
      s.reopen = true;
      what += " (the Vulkan device was lost; the next view opens a new one)";
    }
    throw Error(what, e.code(), e.where());
  }
  report.timings.project_ms = msSince(t_project);
  const auto t1 = std::chrono::steady_clock::now();
  s.detector.classify(s.world, moved, s.world_projection, s.current_projection,
                      cloud_cam != nullptr ? std::span<const float>(s.measured_depth) : std::span<const float>(),
                      report.changes);
  report.timings.classify_ms = msSince(t1);
  const auto t2 = std::chrono::steady_clock::now();
  // Without hypotheses of the caller's, the recogniser stage's from the last view.
  const std::vector<update::Hypothesis> own = hypotheses.empty() && s.recognizer ? recog::hypothesesOf(s.recognitions)
                                                                                  : std::vector<update::Hypothesis>{};
  update::UpdateResult updated = update::updateWorld(
      s.world,
      {.current = moved, .changes = report.changes, .hypotheses = hypotheses.empty() ? own : hypotheses, .database = s.database,
       .params = s.config.update, .eta = s.config.change.eta, .time_s = time_s},
      s.history);
  report.timings.update_ms = msSince(t2);
  std::uint32_t next_id = s.next_hypothesis;
  if (s.recognizer) {
    const auto t3 = std::chrono::steady_clock::now();
    const recog::ViewEvidence view{&s.current_projection, s.projector.get(), sensor.camera, sensor.limits, T_world_cam};
    report.recognitions = s.recognizer->follow(s.recognitions, next_id, updated.world, std::nullopt, &view);
    report.timings.recognize_ms = msSince(t3);
  }
  // Commit: nothing above changed the tracker's state (history only on success, inside updateWorld).
  s.world = std::move(updated.world);
  s.current = std::move(moved);
  if (s.recognizer) {
    s.recognitions = report.recognitions;
    s.next_hypothesis = next_id;
  }
  report.update = std::move(updated.report);
  s.views = report.view;
  report.world_faces = s.world.faces().size();
  report.timings.total_ms = msSince(t0);
  return report;
}

ViewReport SceneTracker::integrate(const recon::OrganizedCloud& cloud_cam, const Eigen::Isometry3d& T_world_cam,
                                   const std::vector<update::Hypothesis>& hypotheses, double time_s) {
  const auto t0 = std::chrono::steady_clock::now();
  sensor::checkRigid(T_world_cam, "integrate: T_world_cam");
  recon::ReconstructResult reconstruction;
  try {
    reconstruction = recon::reconstruct(cloud_cam, impl_->config.reconstruction, impl_->table, T_world_cam);
  } catch (const Error& e) {
    throw Error(fmt::format("integrate: reconstruction failed: {}", e.what()));
  }
  const double reconstruct_ms = msSince(t0);
  ViewReport report = impl_->integrate(reconstruction.brep, &cloud_cam, T_world_cam, hypotheses, time_s);
  report.timings.reconstruct_ms = reconstruct_ms;
  report.timings.total_ms += reconstruct_ms;
  return report;
}

const brep::BRep& SceneTracker::world() const { return impl_->world; }
const gpu::Projection& SceneTracker::lastWorldProjection() const { return impl_->world_projection; }
const gpu::Projection& SceneTracker::lastCurrentProjection() const { return impl_->current_projection; }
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

void SceneTracker::save(const std::filesystem::path& path) const { brep::save(impl_->world, path); }

void SceneTracker::load(const std::filesystem::path& path) { setWorld(brep::load(path)); }

}  // namespace facet
