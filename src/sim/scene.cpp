// Simulated scenes: placing database objects on the table, the arm, the ground-truth B-Rep.
#include "facet/sim/scene.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "facet/brep/geometry.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/core/error.hpp"

namespace facet::sim {

Eigen::Isometry3d TablePose::T_world_object() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x_m, y_m, 0.0);
  return T;
}

Arm makeArm(const Eigen::Vector2d& entry_xy, const Eigen::Vector2d& reach_xy, double height_m) {
  const Eigen::Vector2d d = reach_xy - entry_xy;
  const double length = d.norm();
  if (!(length > 0.15)) throw Error(fmt::format("arm: reach {:.3f} m from the entry point, at least 0.15 m needed", length));
  const double yaw = std::atan2(d.y(), d.x());
  const double hand_len = 0.10, forearm_len = length - hand_len;
  const double slope = 0.25;  // rad, the forearm rises towards the edge
  Arm arm;
  // Hand: flat box at the reach point.
  Eigen::Isometry3d T_hand = Eigen::Isometry3d::Identity();
  T_hand.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector2d hand_c = reach_xy - 0.5 * hand_len * d / length;
  T_hand.translation() = Eigen::Vector3d(hand_c.x(), hand_c.y(), height_m);
  arm.size_m.emplace_back(hand_len, 0.09, 0.03);
  arm.T_world_box.push_back(T_hand);
  // Forearm: from behind the hand back to the entry, tilted up.
  Eigen::Isometry3d T_fore = Eigen::Isometry3d::Identity();
  T_fore.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(slope, Eigen::Vector3d::UnitY()))
                        .toRotationMatrix();
  const Eigen::Vector2d fore_c2 = entry_xy + 0.5 * forearm_len * d / length;
  T_fore.translation() = Eigen::Vector3d(fore_c2.x(), fore_c2.y(), height_m + 0.5 * forearm_len * std::sin(slope) + 0.005);
  arm.size_m.emplace_back(forearm_len, 0.075, 0.065);
  arm.T_world_box.push_back(T_fore);
  return arm;
}

PlacedObject place(const SceneObject& object, const brep::ObjectDatabase& database) {
  const brep::ObjectModel& m = database.at(object.model);
  PlacedObject p;
  p.object = object.id;
  p.model = object.model;
  p.version = object.version;
  p.T_world_object = object.pose.T_world_object();
  p.faces_world = brep::BRep::build(visibleFaceInputs(m.brep)).transformed(p.T_world_object);
  return p;
}

brep::FaceInput tableFace(const TableSpec& table) {
  brep::FaceInput f;
  f.id = 0;
  for (const auto& q : brep::shapes::rectangle(table.size_x_m, table.size_y_m)) f.outer.emplace_back(q.x(), q.y(), 0.0);
  f.plane = brep::Plane{Eigen::Vector3d::UnitZ(), 0.0};
  f.working_surface = true;
  return f;
}

namespace {

// The object's footprint on the table: its bottom face(s) (normal −z at z = 0), placed.
std::vector<brep::Polygon2> footprint(const brep::ObjectModel& m, const TablePose& pose) {
  const Eigen::Isometry3d T = pose.T_world_object();
  std::vector<brep::Polygon2> out;
  for (const auto& f : m.brep.faceInputs()) {
    const Eigen::Vector3d n = f.plane ? f.plane->normal : brep::newellNormal(f.outer);
    double z_max = 0;
    for (const auto& p : f.outer) z_max = std::max(z_max, std::abs(p.z()));
    if (n.z() > -0.999 || z_max > 1e-9) continue;
    brep::Polygon2 poly;
    for (const auto& p : f.outer) poly.outer.push_back((T * p).head<2>());
    if (brep::signedArea(poly.outer) < 0) std::reverse(poly.outer.begin(), poly.outer.end());
    out.push_back(std::move(poly));
  }
  return out;
}

bool footprintsOverlap(const brep::ObjectModel& a, const TablePose& pa, const brep::ObjectModel& b, const TablePose& pb) {
  for (const auto& x : footprint(a, pa)) {
    for (const auto& y : footprint(b, pb)) {
      if (brep::totalArea(brep::intersect(x, y)) > 1e-7) return true;
    }
  }
  return false;
}

}  // namespace

bool isFree(const SceneState& state, const brep::ObjectDatabase& database, const std::string& model,
            const TablePose& pose, const PlacementParams& params, const std::string& ignore_id) {
  const brep::ObjectModel& m = database.at(model);
  const double r = m.radius_m;
  if (std::abs(pose.x_m) + r > state.table.size_x_m / 2 - params.border_m) return false;
  if (std::abs(pose.y_m) + r > state.table.size_y_m / 2 - params.border_m) return false;
  for (const auto& o : state.objects) {
    if (o.id == ignore_id) continue;
    const brep::ObjectModel& mo = database.at(o.model);
    if (std::hypot(o.pose.x_m - pose.x_m, o.pose.y_m - pose.y_m) >= r + mo.radius_m + params.clearance_m) continue;
    // Bounding circles meet: with a clearance that is a conflict; without one, the footprints decide.
    if (params.clearance_m > 0 || footprintsOverlap(m, pose, mo, o.pose)) return false;
  }
  return true;
}

std::optional<TablePose> freePose(const SceneState& state, const brep::ObjectDatabase& database,
                                  const std::string& model, std::uint64_t seed, const PlacementParams& params,
                                  const std::string& ignore_id) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(params.region_min.x(), params.region_max.x());
  std::uniform_real_distribution<double> uy(params.region_min.y(), params.region_max.y());
  std::uniform_real_distribution<double> uyaw(-std::numbers::pi, std::numbers::pi);
  for (int k = 0; k < params.attempts; ++k) {
    const TablePose p{ux(rng), uy(rng), uyaw(rng)};
    if (isFree(state, database, model, p, params, ignore_id)) return p;
  }
  return std::nullopt;
}

std::vector<SceneObject> randomObjects(const brep::ObjectDatabase& database, int count, std::uint64_t seed,
                                       const TableSpec& table, const PlacementParams& params) {
  if (count < 0 || static_cast<std::size_t>(count) > database.size())
    throw Error(fmt::format("randomObjects: {} objects requested, the database has {}", count, database.size()));
  std::mt19937_64 rng(seed);
  for (int restart = 0; restart < 20; ++restart) {
    std::vector<std::size_t> order(database.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), rng);
    SceneState state;
    state.table = table;
    bool ok = true;
    for (int k = 0; k < count && ok; ++k) {
      const std::string& model = database[order[static_cast<std::size_t>(k)]].name;
      const auto pose = freePose(state, database, model, rng(), params);
      if (!pose) {
        ok = false;
        break;
      }
      state.objects.push_back({fmt::format("o{}", k), model, *pose, 0});
    }
    if (ok) return state.objects;
  }
  throw Error(fmt::format("randomObjects: {} objects do not fit on the table (seed {})", count, seed));
}

TruthScene buildTruth(const SceneState& state, const brep::ObjectDatabase& database) {
  TruthScene t;
  std::vector<brep::FaceInput> faces{tableFace(state.table)};
  t.owner[0] = FaceOwner{FaceOwner::Kind::kTable, "", 0, 0};
  PlacementParams loose;
  loose.border_m = 0.0;
  loose.clearance_m = 0.0;
  for (std::size_t k = 0; k < state.objects.size(); ++k) {
    const SceneObject& o = state.objects[k];
    if (!isFree(state, database, o.model, o.pose, loose, o.id))
      throw Error(fmt::format("scene: object '{}' ({}) at ({:.3f}, {:.3f}) leaves the table or overlaps another", o.id,
                              o.model, o.pose.x_m, o.pose.y_m));
    PlacedObject p = place(o, database);
    const brep::FaceId base = static_cast<brep::FaceId>(1000 * (k + 1));
    for (auto f : p.faces_world.faceInputs()) {
      const brep::FaceId model_face = *f.id;
      f.id = base + model_face;
      t.owner[*f.id] = FaceOwner{FaceOwner::Kind::kObject, o.id, o.version, model_face};
      faces.push_back(std::move(f));
    }
    t.objects.push_back(std::move(p));
  }
  if (state.arm) {
    brep::FaceId next = 900000;
    for (std::size_t b = 0; b < state.arm->size_m.size(); ++b) {
      for (auto f : brep::shapes::box(state.arm->size_m[b], state.arm->T_world_box[b])) {
        f.id = next++;
        t.owner[*f.id] = FaceOwner{FaceOwner::Kind::kArm, "arm", 0, brep::kNoFace};
        faces.push_back(std::move(f));
      }
    }
  }
  brep::BuildParams bp;
  bp.snap_tol_m = 1e-6;  // objects stand on the table inside its face; nothing must weld across them
  t.brep = brep::BRep::build(faces, bp);
  return t;
}

}  // namespace facet::sim
