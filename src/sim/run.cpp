// Scenarios through the real pipeline (simulated N10 → reconstruct → SceneTracker), expectations
// checked against the ground truth, pictures, and the paper's dynamic-vs-static comparison.
#include "facet/sim/run.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <tuple>

#include "core/paths.hpp"
#include "core/image_io.hpp"
#include "core/json_util.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/tracker.hpp"

namespace facet::sim {
namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

bool maybe(const brep::Face& f, const brep::Face& g, const change::CorrespondenceParams& eta) {
  if (f.plane.normal.dot(g.plane.normal) < std::cos(eta.normal_angle_max_rad)) return false;
  return std::abs(f.plane.signedDistance(g.centroid)) <= eta.plane_distance_max_m ||
         std::abs(g.plane.signedDistance(f.centroid)) <= eta.plane_distance_max_m;
}

bool matchesAny(const brep::Face& f, const brep::BRep& fb, const brep::BRep& other, const change::CorrespondenceParams& eta) {
  for (const auto& g : other.faces()) {
    if (maybe(f, g, eta) && change::correspond(f, fb, g, other, eta)) return true;
  }
  return false;
}

std::uint64_t mix(std::uint64_t a, std::uint64_t b) {
  std::uint64_t x = a * 0x9E3779B97F4A7C15ull ^ (b + 0x632BE59BD9B4E019ull + (a << 6) + (a >> 2));
  x ^= x >> 31;
  return x * 0xBF58476D1CE4E5B9ull;
}

std::string ownerName(const Attribution& a) {
  switch (a.kind) {
    case Attribution::Kind::kTable: return "table";
    case Attribution::Kind::kArm: return "arm";
    case Attribution::Kind::kObject: return a.present ? a.object : fmt::format("{}#{} (gone)", a.object, a.version);
    case Attribution::Kind::kNone: break;
  }
  return "?";
}

void writeFacesPng(const gpu::Projection& p, const std::filesystem::path& path) {
  std::vector<std::uint8_t> rgb(3 * p.face_id.size(), 35);
  float zmin = std::numeric_limits<float>::infinity(), zmax = 0;
  for (float z : p.depth_m) {
    if (std::isfinite(z)) zmin = std::min(zmin, z), zmax = std::max(zmax, z);
  }
  for (std::size_t k = 0; k < p.face_id.size(); ++k) {
    if (p.face_id[k] == brep::kNoFace) continue;
    const auto c = brep::faceColor(p.face_id[k]);
    const float t = zmax > zmin ? (p.depth_m[k] - zmin) / (zmax - zmin) : 0.0f;
    const float shade = 1.0f - 0.45f * t;  // near is bright
    for (int ch = 0; ch < 3; ++ch) rgb[3 * k + static_cast<std::size_t>(ch)] = static_cast<std::uint8_t>(shade * static_cast<float>(c[static_cast<std::size_t>(ch)]));
  }
  io::writePngRgb(path, p.width, p.height, rgb);
}

void writeCloudPng(const recon::OrganizedCloud& cloud, const std::filesystem::path& path) {
  std::vector<std::uint8_t> rgb(3 * cloud.points.size(), 0);
  float zmin = std::numeric_limits<float>::infinity(), zmax = 0;
  for (const auto& q : cloud.points) {
    if (recon::OrganizedCloud::valid(q)) zmin = std::min(zmin, q.z()), zmax = std::max(zmax, q.z());
  }
  for (std::size_t k = 0; k < cloud.points.size(); ++k) {
    const auto& q = cloud.points[k];
    if (!recon::OrganizedCloud::valid(q)) {
      rgb[3 * k] = 60;  // missing: dark red
      continue;
    }
    const float t = zmax > zmin ? (q.z() - zmin) / (zmax - zmin) : 0.0f;
    const auto g = static_cast<std::uint8_t>(std::clamp(255.0f * (1.0f - 0.8f * t), 0.0f, 255.0f));
    rgb[3 * k] = rgb[3 * k + 1] = rgb[3 * k + 2] = g;
  }
  io::writePngRgb(path, cloud.width, cloud.height, rgb);
}

// Where a face's surface came from, by the simulation's own truth (not by η): the table, an object
// at one placement (id + version), or the arm.
struct Origin {
  FaceOwner::Kind kind = FaceOwner::Kind::kTable;
  std::string object, model;
  std::uint32_t version = 0;
};

std::string originName(const Origin& o) {
  switch (o.kind) {
    case FaceOwner::Kind::kTable: return "table";
    case FaceOwner::Kind::kArm: return "arm";
    case FaceOwner::Kind::kObject: break;
  }
  return fmt::format("{} ({}#{})", o.object, o.model, o.version);
}

// The owner of most of each current face's pixels: the reconstruction's label image against the
// sensor's truth image (same pixel grid). Faces without labelled pixels get no entry.
std::map<brep::FaceId, Origin> currentOrigins(const recon::ReconstructResult& rr, const Capture& cap, const TruthScene& truth) {
  std::map<brep::FaceId, Origin> out;
  if (rr.labels.size() != cap.truth.size()) return out;
  std::map<brep::FaceId, std::map<brep::FaceId, std::size_t>> votes;  // current face → scene face → pixels
  for (std::size_t k = 0; k < rr.labels.size(); ++k) {
    if (rr.labels[k] != brep::kNoFace && cap.truth[k] != brep::kNoFace) ++votes[rr.labels[k]][cap.truth[k]];
  }
  for (const auto& [g, by_scene_face] : votes) {
    // Sum the scene faces' votes per owner (an object's facets all vote for the object).
    std::map<std::tuple<int, std::string, std::uint32_t>, std::size_t> by_owner;
    for (const auto& [sf, count] : by_scene_face) {
      const auto it = truth.owner.find(sf);
      if (it == truth.owner.end()) continue;
      by_owner[{static_cast<int>(it->second.kind), it->second.object, it->second.version}] += count;
    }
    if (by_owner.empty()) continue;
    const auto best = std::max_element(by_owner.begin(), by_owner.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
    Origin o;
    o.kind = static_cast<FaceOwner::Kind>(std::get<0>(best->first));
    o.object = std::get<1>(best->first);
    o.version = std::get<2>(best->first);
    for (const auto& p : truth.objects) {
      if (p.object == o.object) o.model = p.model;
    }
    out[g] = o;
  }
  return out;
}

recon::TableConfig tableConfig(const TableSpec& t) {
  recon::TableConfig c;
  c.plane_world = {Eigen::Vector3d::UnitZ(), 0.0};
  const double x = t.size_x_m / 2, y = t.size_y_m / 2;
  c.extent_world = {{-x, -y, 0}, {x, -y, 0}, {x, y, 0}, {-x, y, 0}};
  return c;
}


}  // namespace

Attribution attribute(const brep::Face& f, const brep::BRep& b, const std::vector<PlacedObject>& present,
                      const std::vector<PlacedObject>& history, const std::vector<brep::BRep>& arms,
                      const change::CorrespondenceParams& eta) {
  Attribution a;
  if (f.working_surface) {
    a.kind = Attribution::Kind::kTable;
    a.present = true;
    return a;
  }
  for (const auto& p : present) {
    if (matchesAny(f, b, p.faces_world, eta)) return {Attribution::Kind::kObject, p.object, p.version, true};
  }
  for (const auto& p : history) {
    if (matchesAny(f, b, p.faces_world, eta)) return {Attribution::Kind::kObject, p.object, p.version, false};
  }
  for (const auto& arm : arms) {
    if (matchesAny(f, b, arm, eta)) return {Attribution::Kind::kArm, "arm", 0, false};
  }
  if (f.plane.normal.z() > std::cos(eta.normal_angle_max_rad) && std::abs(f.centroid.z()) < eta.plane_distance_max_m) {
    a.kind = Attribution::Kind::kTable;  // a table patch not (yet) flagged as working surface
    a.present = true;
  }
  return a;
}

bool ScenarioResult::passed() const {
  for (const auto& v : views) {
    if (!v.failures.empty()) return false;
  }
  return true;
}

std::string ScenarioResult::toJson() const {
  nlohmann::json j;
  j["name"] = name;
  j["passed"] = passed();
  j["final_world_faces"] = world.faces().size();
  j["views"] = nlohmann::json::array();
  for (const auto& v : views) {
    nlohmann::json jv;
    jv["label"] = v.label;
    jv["view"] = v.view;
    std::vector<double> q;
    for (Eigen::Index k = 0; k < v.q_rad.size(); ++k) q.push_back(v.q_rad(k) * 180.0 / 3.14159265358979323846);
    jv["q_deg"] = q;
    jv["T_world_cam"] = json::fromPose(v.T_world_cam);
    jv["cloud_points"] = v.cloud_points;
    jv["current_faces"] = v.current_faces;
    jv["world_faces_before"] = v.world_faces_before;
    jv["world_faces_after"] = v.world_faces_after;
    jv["added"] = v.added;
    jv["validated"] = v.validated;
    jv["removed"] = v.removed;
    jv["occluded"] = v.occluded;
    nlohmann::json owners_c = nlohmann::json::object(), owners_w = nlohmann::json::object();
    for (const auto& [id, o] : v.owners_current) owners_c[std::to_string(id)] = o;
    for (const auto& [id, o] : v.owners_world) owners_w[std::to_string(id)] = o;
    jv["owners_current"] = owners_c;
    jv["owners_world"] = owners_w;
    jv["deleted"] = v.deleted;
    jv["false_removals"] = nlohmann::json::array();
    for (const auto& fr : v.false_removals)
      jv["false_removals"].push_back({{"face", fr.face}, {"owner", fr.owner}, {"rule", fr.rule}, {"area_m2", fr.area_m2}, {"by_eta", fr.by_eta}});
    jv["hypotheses"] = v.hypotheses;
    jv["ghost_faces"] = v.ghost_faces;
    jv["unexplained_faces"] = v.unexplained_faces;
    jv["failures"] = v.failures;
    jv["timings_ms"] = {{"capture", v.timings.capture_ms},   {"reconstruct", v.timings.reconstruct_ms},
                        {"project", v.timings.project_ms},   {"classify", v.timings.classify_ms},
                        {"update", v.timings.update_ms},     {"recognise", v.timings.recognise_ms},
                        {"pipeline", v.timings.pipeline_ms}};
    j["views"].push_back(jv);
  }
  return j.dump(2);
}

struct Runner::Impl {
  RunParams params;
  std::vector<ObjectModel> database;
  update::ObjectDatabase objects;
  SimulatedN10 sensor;

  Impl(RunParams p, std::vector<ObjectModel> db) : params(std::move(p)), database(std::move(db)), sensor(params.sensor) {
    for (const auto& m : database) objects.add(m.name, m.brep);
  }

  ScenarioResult run(const Scenario& scenario, bool static_run);
};

Runner::Runner(RunParams params, std::vector<ObjectModel> database)
    : impl_(std::make_unique<Impl>(std::move(params), std::move(database))) {}
Runner::~Runner() = default;
Runner::Runner(Runner&&) noexcept = default;
Runner& Runner::operator=(Runner&&) noexcept = default;
RunParams& Runner::params() { return impl_->params; }
const std::vector<ObjectModel>& Runner::database() const { return impl_->database; }
std::string Runner::deviceName() const { return impl_->sensor.deviceName(); }
ScenarioResult Runner::run(const Scenario& scenario) { return impl_->run(scenario, false); }
ScenarioResult Runner::runStatic(const Scenario& scenario) { return impl_->run(scenario, true); }

ScenarioResult Runner::Impl::run(const Scenario& scenario, bool static_run) {
  const RunParams& P = params;
  RobotSetup robot = P.robot;
  if (scenario.T_world_base) robot.T_world_base = *scenario.T_world_base;
  TrackerConfig tc;
  tc.sensor = P.sensor.sensor;
  tc.change = P.change;
  tc.update = P.update;
  tc.working_surface = tableFace(scenario.table);
  tc.cpu_projector = P.cpu_projector;
  SceneTracker tracker(tc, objects);
  SimulatedRecognizer recognizer(P.recognizer);
  const recon::TableConfig table = tableConfig(scenario.table);
  const auto& eta = P.change.eta;

  SceneState state;
  state.table = scenario.table;
  state.objects = scenario.objects;
  if (static_run) {
    for (const auto& v : scenario.views) {
      state.arm.reset();
      for (const auto& c : v.changes) applyChange(state, c, database);
    }
    state.arm.reset();
  }
  ScenarioResult result;
  result.name = static_run ? scenario.name + "_static" : scenario.name;
  std::vector<PlacedObject>& history = result.history;
  auto remember = [&](const SceneState& s) {
    for (const auto& o : s.objects) {
      bool known = false;
      for (const auto& h : history) known = known || (h.object == o.id && h.version == o.version);
      if (!known) history.push_back(place(o, database));
    }
  };
  remember(state);
  std::vector<brep::BRep> arms;
  std::vector<update::Hypothesis> hypotheses;
  std::filesystem::path png_dir;
  if (!P.png_dir.empty()) {
    png_dir = P.png_dir / result.name;
    std::filesystem::create_directories(png_dir);
  }
  const std::uint64_t scenario_seed = mix(P.seed, std::hash<std::string>{}(scenario.name) & 0xFFFFFFFFull);
  // World face → where its surface came from (the current face it was inserted from), for the false
  // removals: kept across views, entries leave with their faces.
  std::map<brep::FaceId, Origin> origin;

  for (std::size_t k = 0; k < scenario.views.size(); ++k) {
    const ViewSpec& spec = scenario.views[k];
    const std::string ctx = fmt::format("{}: view {} ({})", scenario.name, k, spec.label);
    ViewResult vr;
    vr.label = spec.label;
    vr.view = static_cast<std::uint32_t>(k);
    if (!static_run) {
      state.arm.reset();  // the arm is there for one view only
      for (const auto& c : spec.changes) {
        try {
          applyChange(state, c, database);
        } catch (const Error& e) {
          throw Error(fmt::format("{}: {}", ctx, e.what()));
        }
      }
      remember(state);
    }
    const TruthScene truth = buildTruth(state, database);
    if (state.arm) {
      std::vector<brep::FaceInput> arm_faces;
      for (const auto& [id, owner] : truth.owner) {
        if (owner.kind == FaceOwner::Kind::kArm) arm_faces.push_back(truth.brep.faceInputs()[static_cast<std::size_t>(truth.brep.findFace(id))]);
      }
      arms.push_back(brep::BRep::build(arm_faces));
    }
    const ReachedView reached = spec.q_rad ? viewFromJoints(robot, *spec.q_rad) : reachView(robot, *spec.eye, *spec.target, ctx);
    vr.T_world_cam = reached.T_world_cam;
    vr.q_rad = reached.q_rad;

    auto t = Clock::now();
    const Capture cap = sensor.capture(truth.brep, reached.T_world_cam, mix(scenario_seed, k));
    vr.timings.capture_ms = msSince(t);
    vr.cloud_points = cap.measured;
    t = Clock::now();
    recon::ReconstructResult rr;
    try {
      rr = recon::reconstruct(cap.cloud, P.recon, table, reached.T_world_cam);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: reconstruction: {}", ctx, e.what()));
    }
    vr.timings.reconstruct_ms = msSince(t);
    vr.current_faces = rr.brep.faces().size();

    const brep::BRep world_before = tracker.world();
    vr.world_faces_before = world_before.faces().size();
    vr.hypotheses = hypotheses.size();
    ViewReport report;
    try {
      report = tracker.integrate(rr.brep, reached.T_world_cam, hypotheses);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: {}", ctx, e.what()));
    }
    vr.timings.project_ms = report.timings.project_ms;
    vr.timings.classify_ms = report.timings.classify_ms;
    vr.timings.update_ms = report.timings.update_ms;
    vr.timings.pipeline_ms = vr.timings.reconstruct_ms + report.timings.total_ms;
    const brep::BRep& world_after = tracker.world();
    vr.world_faces_after = world_after.faces().size();
    vr.added = report.changes.added;
    vr.validated = report.changes.validated;
    vr.removed = report.changes.removed;
    vr.occluded = report.changes.occluded;
    vr.deleted = report.update.deleted.size();

    // False removals: deleted faces whose surface is still there, by the bookkeeping of origins.
    {
      const std::map<brep::FaceId, Origin> from_current = currentOrigins(rr, cap, truth);
      auto presentNow = [&](const Origin& o) {
        if (o.kind == FaceOwner::Kind::kTable) return true;
        if (o.kind == FaceOwner::Kind::kArm) return false;  // there for one view only
        for (const auto& x : state.objects) {
          if (x.id == o.object && x.version == o.version) return true;
        }
        return false;
      };
      for (const auto& d : report.update.deleted) {
        if (d.rule == "merged") continue;  // its surface lives on in the face it was merged into
        if (world_before.findFace(d.face) == brep::kInvalid) continue;
        const brep::Face& f = world_before.face(d.face);
        Origin o;
        bool by_eta = false;
        if (const auto it = origin.find(d.face); it != origin.end()) {
          o = it->second;
        } else if (!f.working_surface) {
          // No record (should not happen): the ground truth by η, as for the reports.
          const Attribution a = attribute(f, world_before, truth.objects, history, arms, eta);
          by_eta = true;
          if (a.kind == Attribution::Kind::kNone || a.kind == Attribution::Kind::kArm) continue;
          o.kind = a.kind == Attribution::Kind::kTable ? FaceOwner::Kind::kTable : FaceOwner::Kind::kObject;
          o.object = a.object;
          o.version = a.version;
          for (const auto& h : history) {
            if (h.object == a.object && h.version == a.version) o.model = h.model;
          }
        }
        if (presentNow(o)) vr.false_removals.push_back({d.face, originName(o), d.rule, f.area_m2, by_eta});
      }
      for (const auto& d : report.update.deleted) origin.erase(d.face);
      // Faces new in the world: an added current face (same plane, nearly the same centroid: the
      // update inserts C's loops as they are, up to snapping), else a piece split off a merged face.
      for (const auto& f : world_after.faces()) {
        if (world_before.findFace(f.id) != brep::kInvalid) continue;
        const Origin* best = nullptr;
        double best_m = 0.005;
        for (brep::FaceId g : report.changes.added) {
          const brep::Face& c = rr.brep.face(g);
          const auto it = from_current.find(g);
          if (it == from_current.end() || f.plane.normal.dot(c.plane.normal) < 0.999) continue;
          const double d_m = (f.centroid - c.centroid).norm();
          if (d_m < best_m) best = &it->second, best_m = d_m;
        }
        if (!best) {
          for (brep::FaceId m : report.update.merged) {
            const auto it = origin.find(m);
            if (it == origin.end() || world_before.findFace(m) == brep::kInvalid) continue;
            const brep::Face& w = world_before.face(m);
            if (f.plane.normal.dot(w.plane.normal) >= 0.999 && std::abs(w.plane.signedDistance(f.centroid)) < 0.002) best = &it->second;
          }
        }
        if (best) origin[f.id] = *best;
      }
      for (auto it = origin.begin(); it != origin.end();) {
        it = world_after.findFace(it->first) == brep::kInvalid ? origin.erase(it) : std::next(it);
      }
    }

    // Ground truth: who owns the faces of each set, and the expectations.
    auto attr = [&](const brep::BRep& b, brep::FaceId id) {
      return attribute(b.face(id), b, truth.objects, history, arms, eta);
    };
    std::map<brep::FaceId, Attribution> before, current;
    for (const auto& f : world_before.faces()) before[f.id] = attr(world_before, f.id);
    for (const auto& f : rr.brep.faces()) current[f.id] = attr(rr.brep, f.id);
    for (auto id : vr.added) vr.owners_current[id] = ownerName(current[id]);
    for (const auto* set : {&vr.validated, &vr.removed, &vr.occluded}) {
      for (auto id : *set) vr.owners_world[id] = ownerName(before[id]);
    }
    std::map<std::string, int> after_faces;  // object id (any version) / "arm" → faces in the world after
    for (const auto& f : world_after.faces()) {
      const Attribution a = attr(world_after, f.id);
      if (a.kind == Attribution::Kind::kObject) ++after_faces[a.object];
      if (a.kind == Attribution::Kind::kArm) ++after_faces["arm"];
      if ((a.kind == Attribution::Kind::kObject || a.kind == Attribution::Kind::kArm) && !a.present) ++vr.ghost_faces;
      if (a.kind == Attribution::Kind::kNone) ++vr.unexplained_faces;
    }
    auto countIn = [&](const std::vector<brep::FaceId>& set, const std::map<brep::FaceId, Attribution>& owner,
                       const std::string& object) {
      int n = 0;
      for (auto id : set) {
        const Attribution& a = owner.at(id);
        n += (object == "arm" ? a.kind == Attribution::Kind::kArm : (a.kind == Attribution::Kind::kObject && a.object == object)) ? 1 : 0;
      }
      return n;
    };
    const Expectation& e = spec.expect;
    auto fail = [&](std::string s) { vr.failures.push_back(std::move(s)); };
    for (const auto& o : e.removed) {
      if (countIn(vr.removed, before, o) == 0) fail(fmt::format("'{}': expected in R, none of its faces is", o));
      if (after_faces[o] > 0) fail(fmt::format("'{}': removed, but {} of its faces are left in the world", o, after_faces[o]));
    }
    for (const auto& o : e.occluded) {
      if (countIn(vr.removed, before, o) > 0) fail(fmt::format("'{}': expected occluded, {} faces in R", o, countIn(vr.removed, before, o)));
      if (countIn(vr.occluded, before, o) == 0) fail(fmt::format("'{}': expected in O, none of its faces is", o));
      if (after_faces[o] == 0) fail(fmt::format("'{}': occluded, but no face of it is left in the world", o));
    }
    for (const auto& o : e.validated) {
      if (countIn(vr.validated, before, o) == 0) fail(fmt::format("'{}': expected in V, none of its faces is", o));
      if (countIn(vr.removed, before, o) > 0) fail(fmt::format("'{}': expected validated, {} faces in R", o, countIn(vr.removed, before, o)));
      if (after_faces[o] == 0) fail(fmt::format("'{}': validated, but no face of it is left in the world", o));
    }
    for (const auto& o : e.added) {
      if (countIn(vr.added, current, o) == 0) fail(fmt::format("'{}': expected in A, none of its faces is", o));
      if (after_faces[o] == 0) fail(fmt::format("'{}': added, but no face of it is in the world", o));
    }
    if (e.arm_added) {
      if (countIn(vr.added, current, "arm") == 0) fail("arm: expected in A, none of its faces is");
      if (after_faces["arm"] == 0) fail("arm: added, but no face of it is in the world");
    }
    if (e.arm_gone && after_faces["arm"] > 0) fail(fmt::format("arm: gone, but {} of its faces are left in the world", after_faces["arm"]));
    if (e.nothing_removed && !vr.removed.empty()) {
      std::string who;
      for (auto id : vr.removed) who += fmt::format(" {}({})", id, vr.owners_world[id]);
      fail(fmt::format("expected R empty, it holds{}", who));
    }

    if (!png_dir.empty()) {
      const std::string stem = fmt::format("{}_{}", k, spec.label);
      const auto& limits = tc.sensor.limits;
      const gpu::Projection pw = sensor.render(world_before, reached.T_world_cam, limits);
      const gpu::Projection pc = sensor.render(rr.brep, reached.T_world_cam, limits);
      writeFacesPng(pw, png_dir / (stem + "_world_before.png"));
      writeFacesPng(sensor.render(world_after, reached.T_world_cam, limits), png_dir / (stem + "_world_after.png"));
      change::writeOverlayPng(report.changes, pw, pc, png_dir / (stem + "_overlay.png"));
      writeCloudPng(cap.cloud, png_dir / (stem + "_cloud.png"));
      brep::save(rr.brep, png_dir / (stem + "_current.json"));
      brep::save(world_after, png_dir / (stem + "_world_after.json"));
    }

    t = Clock::now();
    hypotheses = recognizer.recognise(world_after, history, eta, mix(scenario_seed, 1000 + k));
    vr.timings.recognise_ms = msSince(t);
    result.views.push_back(std::move(vr));
    if (k + 1 == scenario.views.size()) result.present = truth.objects;
  }
  result.world = tracker.world();
  result.final_hypotheses = hypotheses;
  return result;
}

Comparison& Comparison::operator+=(const Comparison& o) {
  dynamic_faces += o.dynamic_faces;
  static_faces += o.static_faces;
  matched_dynamic += o.matched_dynamic;
  matched_static += o.matched_static;
  unmatched_dynamic += o.unmatched_dynamic;
  unmatched_static += o.unmatched_static;
  residual += o.residual;
  residual_dynamic += o.residual_dynamic;
  residual_static += o.residual_static;
  ghost_faces += o.ghost_faces;
  missing_faces += o.missing_faces;
  unexplained_faces += o.unexplained_faces;
  false_removals += o.false_removals;
  notes.insert(notes.end(), o.notes.begin(), o.notes.end());
  return *this;
}

Comparison compare(const ScenarioResult& dyn, const ScenarioResult& stat, const std::vector<ObjectModel>& /*database*/,
                   const change::CorrespondenceParams& eta) {
  Comparison c;
  const brep::BRep& D = dyn.world;
  const brep::BRep& S = stat.world;
  c.dynamic_faces = D.faces().size();
  c.static_faces = S.faces().size();
  auto explained = [&](const brep::Face& f, const brep::BRep& b) {
    if (f.working_surface) return true;  // the working surface is known (paper 3.2)
    for (const auto& p : dyn.present) {
      if (matchesAny(f, b, p.faces_world, eta)) return true;  // f(h) of a validated hypothesis
    }
    return false;
  };
  std::vector<brep::BRep> no_arms;
  auto describe = [&](const char* side, const brep::Face& f, const brep::BRep& b, const std::vector<PlacedObject>& hist) {
    const Attribution a = attribute(f, b, dyn.present, hist, no_arms, eta);
    return fmt::format("{} face {} ({:.4f} m², normal ({:.2f}, {:.2f}, {:.2f}), centroid ({:.3f}, {:.3f}, {:.3f})): {}", side,
                       f.id, f.area_m2, f.plane.normal.x(), f.plane.normal.y(), f.plane.normal.z(), f.centroid.x(),
                       f.centroid.y(), f.centroid.z(), a.kind == Attribution::Kind::kNone ? "matches nothing ever there (arm or junk)" : ownerName(a));
  };
  for (const auto& f : D.faces()) {
    if (matchesAny(f, D, S, eta)) {
      ++c.matched_dynamic;
    } else {
      ++c.unmatched_dynamic;
      if (!explained(f, D)) {
        ++c.residual_dynamic;
        c.notes.push_back(fmt::format("{}: residual {}", dyn.name, describe("dynamic", f, D, dyn.history)));
      }
    }
  }
  for (const auto& f : S.faces()) {
    if (matchesAny(f, S, D, eta)) {
      ++c.matched_static;
    } else {
      ++c.unmatched_static;
      if (!explained(f, S)) {
        ++c.residual_static;
        c.notes.push_back(fmt::format("{}: residual {}", dyn.name, describe("static", f, S, stat.history)));
      }
    }
  }
  c.residual = c.residual_dynamic + c.residual_static;
  // Against the truth: ghosts (dynamic faces of things gone) and missing faces.
  std::vector<brep::BRep> arms;  // arm faces match no placement: they show up as unexplained
  for (const auto& f : D.faces()) {
    const Attribution a = attribute(f, D, dyn.present, dyn.history, arms, eta);
    if (a.kind == Attribution::Kind::kObject && !a.present) {
      ++c.ghost_faces;
      c.notes.push_back(fmt::format("{}: ghost {}", dyn.name, describe("dynamic", f, D, dyn.history)));
    } else if (a.kind == Attribution::Kind::kNone) {
      ++c.unexplained_faces;
      ++c.ghost_faces;  // nothing there explains it: the arm or junk, a ghost as well
      c.notes.push_back(fmt::format("{}: ghost {}", dyn.name, describe("dynamic", f, D, dyn.history)));
    }
  }
  for (const auto& v : dyn.views) {
    for (const auto& fr : v.false_removals) {
      ++c.false_removals;
      c.notes.push_back(fmt::format("{}: false removal in view {} ({}): world face {} of {}: {:.4f} m², rule {}{}", dyn.name,
                                    v.view, v.label, fr.face, fr.owner, fr.area_m2, fr.rule, fr.by_eta ? ", owner by eta" : ""));
    }
  }
  for (const auto& p : dyn.present) {
    for (const auto& g : p.faces_world.faces()) {
      bool in_static = false, in_dynamic = false;
      for (const auto& f : S.faces()) in_static = in_static || (maybe(f, g, eta) && change::correspond(f, S, g, p.faces_world, eta));
      if (!in_static) continue;
      for (const auto& f : D.faces()) in_dynamic = in_dynamic || (maybe(f, g, eta) && change::correspond(f, D, g, p.faces_world, eta));
      if (!in_dynamic) {
        ++c.missing_faces;
        c.notes.push_back(fmt::format("{}: missing face {} of {} ({}, {:.4f} m²): in the static run, not in the dynamic one",
                                      dyn.name, g.id, p.object, p.model, g.area_m2));
      }
    }
  }
  return c;
}

Percentiles percentiles(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) {
    const std::size_t i = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1;
    return v[std::min(v.size() - 1, i)];
  };
  const std::size_t n = v.size();
  const double median = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  return {median, at(0.95)};
}

namespace {

nlohmann::json comparisonJson(const Comparison& c) {
  return {{"dynamic_faces", c.dynamic_faces},         {"static_faces", c.static_faces},
          {"matched_dynamic", c.matched_dynamic},     {"matched_static", c.matched_static},
          {"unmatched_dynamic", c.unmatched_dynamic}, {"unmatched_static", c.unmatched_static},
          {"residual", c.residual},                   {"residual_dynamic", c.residual_dynamic},
          {"residual_static", c.residual_static},     {"ghost_faces", c.ghost_faces},
          {"missing_faces", c.missing_faces},         {"unexplained_faces", c.unexplained_faces},
          {"false_removals", c.false_removals}};
}

nlohmann::json timingsJson(const std::map<std::string, std::vector<double>>& stage_ms) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [stage, v] : stage_ms) {
    const Percentiles p = percentiles(v);
    j[stage] = {{"median", p.median}, {"p95", p.p95}, {"views", v.size()}};
  }
  return j;
}

}  // namespace

std::string EvaluationResult::toJson() const {
  nlohmann::json j;
  j["format"] = "facet.eval/1";
  j["seeds"] = seeds;
  j["sensor"] = sensor;
  j["failed_runs"] = errors;
  std::map<std::string, Comparison> per_scene;
  std::map<std::string, nlohmann::json> per_seed;
  for (const auto& r : runs) {
    per_scene[r.scene] += r.comparison;
    nlohmann::json one = comparisonJson(r.comparison);
    one["seed"] = r.seed;
    one["seconds"] = r.seconds;
    if (!r.error.empty()) one["error"] = r.error;
    per_seed[r.scene].push_back(one);
  }
  j["scenes"] = nlohmann::json::object();
  for (const auto& [name, c] : per_scene) {
    nlohmann::json js = comparisonJson(c);
    js["per_seed"] = per_seed[name];
    j["scenes"][name] = js;
  }
  j["total"] = comparisonJson(total);
  nlohmann::json mean = nlohmann::json::object();
  const nlohmann::json totals = comparisonJson(total);
  for (auto it = totals.begin(); it != totals.end(); ++it)
    mean[it.key()] = seeds ? it->get<double>() / static_cast<double>(seeds) : 0.0;
  j["mean_per_seed"] = mean;
  j["timings_ms"] = timingsJson(stage_ms);
  j["notes"] = total.notes;
  return j.dump(2) + "\n";
}

std::string paperTable(const EvaluationResult& r) {
  const double n = r.seeds ? static_cast<double>(r.seeds) : 1.0;
  const Comparison& t = r.total;
  auto m = [&](std::size_t v) { return static_cast<double>(v) / n; };
  std::string s;
  s += fmt::format("{:<44} {:>11}   {}\n", "", "paper", fmt::format("ours (mean of {} seed{})", r.seeds, r.seeds == 1 ? "" : "s"));
  s += fmt::format("{:<44} {:>11}   {:.1f} / {:.1f}\n", "faces, dynamic / static", "126 / 120", m(t.dynamic_faces), m(t.static_faces));
  s += fmt::format("{:<44} {:>11}   {:.1f} / {:.1f}\n", "faces with an eta-match in the other", "97 / 98", m(t.matched_dynamic), m(t.matched_static));
  s += fmt::format("{:<44} {:>11}   {:.1f} / {:.1f}\n", "faces without one", "29 / 28", m(t.unmatched_dynamic), m(t.unmatched_static));
  s += fmt::format("{:<44} {:>11}   {:.1f}  ({} in all runs)\n", "left after the validated hypotheses", "1", m(t.residual), t.residual);
  s += fmt::format("{:<44} {:>11}   {:.1f}  ({} in all runs)\n", "ghost faces (objects/arm no longer there)", "n/a", m(t.ghost_faces), t.ghost_faces);
  s += fmt::format("{:<44} {:>11}   {:.1f}  ({} in all runs)\n", "missing faces (static has them, dynamic not)", "n/a", m(t.missing_faces), t.missing_faces);
  s += fmt::format("{:<44} {:>11}   {:.1f}  ({} in all runs)\n", "false removals (unchanged faces deleted)", "n/a", m(t.false_removals), t.false_removals);
  return s;
}

std::filesystem::path defaultCalibDir() {
  return paths::findShipped("FACET_CALIB_DIR", "calib", "ensenso_n10.json");
}

std::filesystem::path simSensorPath(const std::filesystem::path& calib_dir, const std::string& sim_sensor) {
  const bool is_path = sim_sensor.find('/') != std::string::npos || std::filesystem::path(sim_sensor).extension() == ".json";
  return is_path ? std::filesystem::path(sim_sensor) : calib_dir / ("sim_" + sim_sensor + ".json");
}

RunParams loadRunParams(const std::filesystem::path& calib_dir, const std::string& sim_sensor) {
  RunParams p;
  const std::filesystem::path file = simSensorPath(calib_dir, sim_sensor);
  if (std::filesystem::exists(file)) {
    p.sensor = loadSimSensorConfig(file);
  } else if (sim_sensor != "n10") {  // the N10 falls back to its nominal values; a sensor asked for must be there
    throw Error(fmt::format("simulated sensor '{}': no file {}", sim_sensor, file.string()));
  }
  p.robot = loadRobotSetup(calib_dir);
  return p;
}

std::vector<ObjectModel> loadDatabase(const std::filesystem::path& data_dir) {
  if (std::filesystem::exists(data_dir / "objects" / "index.json")) return loadObjects(data_dir / "objects");
  return builtinObjects();
}

std::vector<Scenario> evaluationScenes(const std::filesystem::path& data_dir, const std::vector<ObjectModel>& database,
                                       int count) {
  std::vector<Scenario> out;
  for (int i = 0; i < count; ++i) {
    const auto path = data_dir / "scenarios" / fmt::format("eval_{}.json", i + 1);
    out.push_back(std::filesystem::exists(path) ? loadScenario(path)
                                                : evaluationScene(i % 5, database, static_cast<std::uint64_t>(i + 1)));
  }
  return out;
}

EvaluationResult evaluate(Runner& runner, const std::vector<Scenario>& scenes, const std::vector<std::uint64_t>& seeds,
                          const std::function<void(const SceneEvaluation&, std::size_t, std::size_t)>& progress) {
  EvaluationResult out;
  out.seeds = seeds.size();
  out.sensor = runner.params().sensor.name;
  const std::uint64_t saved_seed = runner.params().seed;
  const std::size_t total = scenes.size() * seeds.size();
  for (std::uint64_t seed : seeds) {
    for (const auto& scene : scenes) {
      const auto t0 = Clock::now();
      runner.params().seed = seed;
      SceneEvaluation e;
      e.scene = scene.name;
      e.seed = seed;
      ScenarioResult dyn, stat;
      try {
        dyn = runner.run(scene);
        stat = runner.runStatic(scene);
      } catch (const Error& err) {
        e.error = err.what();
        e.seconds = msSince(t0) / 1000.0;
        e.comparison.notes.push_back(fmt::format("seed {}: {}: run failed: {}", seed, scene.name, e.error));
        out.total.notes.push_back(e.comparison.notes.back());
        ++out.errors;
        out.runs.push_back(e);
        if (progress) progress(out.runs.back(), out.runs.size(), total);
        continue;
      }
      e.comparison = compare(dyn, stat, runner.database(), runner.params().change.eta);
      for (auto& note : e.comparison.notes) note = fmt::format("seed {}: {}", seed, note);
      e.seconds = msSince(t0) / 1000.0;
      for (const auto* run : {&dyn, &stat}) {
        for (const auto& v : run->views) {
          out.stage_ms["capture"].push_back(v.timings.capture_ms);
          out.stage_ms["reconstruct"].push_back(v.timings.reconstruct_ms);
          out.stage_ms["project"].push_back(v.timings.project_ms);
          out.stage_ms["classify"].push_back(v.timings.classify_ms);
          out.stage_ms["update"].push_back(v.timings.update_ms);
          out.stage_ms["recognise"].push_back(v.timings.recognise_ms);
          out.stage_ms["pipeline"].push_back(v.timings.pipeline_ms);
        }
      }
      out.total += e.comparison;
      out.runs.push_back(e);
      if (progress) progress(out.runs.back(), out.runs.size(), total);
    }
  }
  runner.params().seed = saved_seed;
  return out;
}

}  // namespace facet::sim
