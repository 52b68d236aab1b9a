// Simulated scenes: placing database objects on the table, the arm, the ground-truth B-Rep.
#include "facet/sim/scene.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <random>

#include "facet/brep/geometry.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/core/error.hpp"

namespace facet::sim {

Eigen::Isometry3d TablePose::T_world_object() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x_m, y_m, z_m);
  return T;
}

std::string_view armShapeName(ArmShape shape) { return shape == ArmShape::kRound ? "round" : "boxes"; }

ArmShape parseArmShape(const std::string& name, const std::string& context) {
  for (const auto shape : {ArmShape::kBoxes, ArmShape::kRound}) {
    if (name == armShapeName(shape)) return shape;
  }
  throw Error(fmt::format("{}: arm_shape '{}' is not one of boxes, round", context, name), ErrorCode::kInvalidArgument);
}

namespace {

constexpr double kHandLength_m = 0.10;
constexpr double kArmSlope_rad = 0.25;  // a floating forearm rises towards the edge
constexpr int kForearmSides = 14;
constexpr double kForearmRadiusEntry_m = 0.040;
constexpr double kForearmRadiusWrist_m = 0.030;
constexpr int kHandSides = 12;
constexpr double kHandWidth_m = 0.085;
constexpr double kHandThickness_m = 0.03;
constexpr double kHeldGap_m = 0.002;  // between the hand's tip and the held object's footprint

// Faces lying on the table (normal −z in z = 0): nothing sees them, and they would lie in the table's face.
void dropFacesOnTable(std::vector<brep::FaceInput>& faces) {
  std::erase_if(faces, [](const brep::FaceInput& f) {
    const Eigen::Vector3d n = f.plane ? f.plane->normal : brep::newellNormal(f.outer).normalized();
    double z_max = 0;
    for (const auto& p : f.outer) z_max = std::max(z_max, std::abs(p.z()));
    return n.z() < -0.999 && z_max < 1e-9;
  });
}

// Counter-clockwise convex hull of points in the table plane (monotone chain).
brep::Polygon2 convexHull(std::vector<Eigen::Vector2d> pts) {
  std::sort(pts.begin(), pts.end(),
            [](const auto& a, const auto& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
  };
  std::vector<Eigen::Vector2d> hull(2 * pts.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  for (std::size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], pts[i - 1]) <= 0) --k;
    hull[k++] = pts[i - 1];
  }
  hull.resize(k > 1 ? k - 1 : k);
  return brep::Polygon2{hull, {}};
}

brep::Polygon2 hullOf(const std::vector<brep::FaceInput>& faces) {
  std::vector<Eigen::Vector2d> pts;
  for (const auto& f : faces) {
    for (const auto& p : f.outer) pts.push_back(p.head<2>());
  }
  return convexHull(std::move(pts));
}

// A tessellated, tapering forearm from axis point e (radius r_e) to w (radius r_w), one facet
// centred straight below the axis (the one lying on the table when resting). Lateral facets are
// planar (a frustum of a regular pyramid); loops run counter-clockwise seen from outside.
std::vector<brep::FaceInput> frustum(const Eigen::Vector3d& e, const Eigen::Vector3d& w, double r_e, double r_w) {
  const Eigen::Vector3d x = (w - e).normalized();
  const Eigen::Vector3d y = Eigen::Vector3d::UnitZ().cross(x).normalized();
  const Eigen::Vector3d z = x.cross(y);
  const int n = kForearmSides;
  std::vector<Eigen::Vector3d> ring_e, ring_w;
  for (int i = 0; i < n; ++i) {
    const double th = -std::numbers::pi / 2 - std::numbers::pi / n + 2 * std::numbers::pi * i / n;
    const Eigen::Vector3d radial = std::cos(th) * y + std::sin(th) * z;
    ring_e.push_back(e + r_e * radial);
    ring_w.push_back(w + r_w * radial);
  }
  std::vector<brep::FaceInput> faces;
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    brep::FaceInput f;
    f.outer = {ring_e[static_cast<std::size_t>(i)], ring_e[static_cast<std::size_t>(j)],
               ring_w[static_cast<std::size_t>(j)], ring_w[static_cast<std::size_t>(i)]};
    faces.push_back(std::move(f));
  }
  brep::FaceInput cap_w;
  cap_w.outer = ring_w;  // counter-clockwise about +x: seen from the wrist side
  faces.push_back(std::move(cap_w));
  brep::FaceInput cap_e;
  cap_e.outer.assign(ring_e.rbegin(), ring_e.rend());
  faces.push_back(std::move(cap_e));
  return faces;
}

}  // namespace

Arm makeArm(const ArmParams& p, const brep::ObjectDatabase& database) {
  const Eigen::Vector2d d = p.reach_xy - p.entry_xy;
  const double length = d.norm();
  if (!(length > 0.15))
    throw Error(fmt::format("arm: reach_xy is {:.3f} m from entry_xy, at least 0.15 m needed", length));
  if (!std::isfinite(p.height_m) || p.height_m < 0)
    throw Error(fmt::format("arm: height_m {} must be a finite height above the table (≥ 0)", p.height_m));
  const brep::ObjectModel* held = nullptr;
  if (!p.holding.empty()) {
    held = database.find(p.holding);
    if (held == nullptr) throw Error(fmt::format("arm: holding '{}' is not in the object database", p.holding));
  }
  const Eigen::Vector2d u = d / length;
  const double yaw = std::atan2(u.y(), u.x());
  const Eigen::AngleAxisd R_yaw(yaw, Eigen::Vector3d::UnitZ());
  const double forearm_len = length - kHandLength_m;
  const double hand_bottom = p.resting ? 0.0 : p.height_m;
  const Eigen::Vector2d hand_c = p.reach_xy - 0.5 * kHandLength_m * u;
  const Eigen::Vector2d wrist = p.entry_xy + forearm_len * u;
  Arm arm;
  std::vector<brep::FaceInput> forearm, hand;
  if (p.shape == ArmShape::kBoxes) {
    Eigen::Isometry3d T_hand = Eigen::Isometry3d::Identity();
    T_hand.linear() = R_yaw.toRotationMatrix();
    T_hand.translation() = Eigen::Vector3d(hand_c.x(), hand_c.y(), hand_bottom);
    hand = brep::shapes::box({kHandLength_m, 0.09, 0.03}, T_hand);
    Eigen::Isometry3d T_fore = Eigen::Isometry3d::Identity();
    const Eigen::Vector2d fore_c = p.entry_xy + 0.5 * forearm_len * u;
    if (p.resting) {
      T_fore.linear() = R_yaw.toRotationMatrix();
      T_fore.translation() = Eigen::Vector3d(fore_c.x(), fore_c.y(), 0.0);
    } else {  // tilted up towards the edge, as it always was
      T_fore.linear() = (R_yaw * Eigen::AngleAxisd(kArmSlope_rad, Eigen::Vector3d::UnitY())).toRotationMatrix();
      T_fore.translation() =
          Eigen::Vector3d(fore_c.x(), fore_c.y(), p.height_m + 0.5 * forearm_len * std::sin(kArmSlope_rad) + 0.005);
    }
    forearm = brep::shapes::box({forearm_len, 0.075, 0.065}, T_fore);
  } else {
    const double a_e = kForearmRadiusEntry_m * std::cos(std::numbers::pi / kForearmSides);  // apothems
    const double a_w = kForearmRadiusWrist_m * std::cos(std::numbers::pi / kForearmSides);
    Eigen::Vector3d e, w;
    if (p.resting) {
      // Tilted by tau so that the bottom facet lies in z = 0 from the edge to the wrist: the axis
      // ends stand a·cos(tau) high, and tan(tau) = their difference over forearm_len (a fixed point).
      double tau = 0.0;
      for (int k = 0; k < 20; ++k) tau = std::atan((a_e - a_w) * std::cos(tau) / forearm_len);
      const double cos_tau = std::cos(tau);
      e = Eigen::Vector3d(p.entry_xy.x(), p.entry_xy.y(), a_e * cos_tau);
      w = Eigen::Vector3d(wrist.x(), wrist.y(), a_w * cos_tau);
    } else {
      w = Eigen::Vector3d(wrist.x(), wrist.y(), p.height_m + 0.5 * kHandThickness_m);
      e = Eigen::Vector3d(p.entry_xy.x(), p.entry_xy.y(), w.z() + forearm_len * std::tan(kArmSlope_rad));
    }
    forearm = frustum(e, w, kForearmRadiusEntry_m, kForearmRadiusWrist_m);
    brep::Ring2 outline;
    for (const auto& q : brep::shapes::regularPolygon(kHandSides, 1.0)) {
      outline.emplace_back(0.5 * kHandLength_m * q.x(), 0.5 * kHandWidth_m * q.y());
    }
    Eigen::Isometry3d T_hand = Eigen::Isometry3d::Identity();
    T_hand.linear() = R_yaw.toRotationMatrix();
    T_hand.translation() = Eigen::Vector3d(hand_c.x(), hand_c.y(), hand_bottom);
    hand = brep::shapes::prism(brep::Polygon2{outline, {}}, kHandThickness_m, T_hand);
  }
  if (p.resting) {
    dropFacesOnTable(forearm);
    dropFacesOnTable(hand);
    arm.footprint = {hullOf(forearm), hullOf(hand)};
  }
  arm.faces = hand;  // the hand first: the boxes arm's face IDs stay as they always were
  arm.faces.insert(arm.faces.end(), forearm.begin(), forearm.end());
  if (held != nullptr) {
    const Eigen::Vector2d at = p.reach_xy + (held->radius_m + kHeldGap_m) * u;
    arm.T_world_held = Eigen::Isometry3d::Identity();
    arm.T_world_held.linear() = R_yaw.toRotationMatrix();
    arm.T_world_held.translation() = Eigen::Vector3d(at.x(), at.y(), hand_bottom);
    std::vector<brep::FaceInput> faces = p.resting ? visibleFaceInputs(held->brep) : held->brep.faceInputs();
    for (auto& f : faces) {
      for (auto& q : f.outer) q = arm.T_world_held * q;
      for (auto& h : f.holes) {
        for (auto& q : h) q = arm.T_world_held * q;
      }
      if (f.plane) {
        const Eigen::Vector3d n = arm.T_world_held.linear() * f.plane->normal;
        f.plane = brep::Plane{n, n.dot(arm.T_world_held * (f.plane->offset_m * f.plane->normal))};
      }
    }
    if (p.resting) arm.footprint.push_back(hullOf(faces));
    arm.held_faces = faces.size();
    arm.holding = p.holding;
    arm.faces.insert(arm.faces.end(), faces.begin(), faces.end());
  }
  return arm;
}

Arm makeArm(const Eigen::Vector2d& entry_xy, const Eigen::Vector2d& reach_xy, double height_m) {
  ArmParams p;
  p.entry_xy = entry_xy;
  p.reach_xy = reach_xy;
  p.height_m = height_m;
  return makeArm(p, brep::ObjectDatabase{});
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

// The model's flat top faces at its full height (normal +z), placed, with their holes.
std::vector<brep::Polygon2> topFaces(const brep::ObjectModel& m, const TablePose& pose) {
  const Eigen::Isometry3d T = pose.T_world_object();
  std::vector<brep::Polygon2> out;
  for (const auto& f : m.brep.faceInputs()) {
    const Eigen::Vector3d n = f.plane ? f.plane->normal : brep::newellNormal(f.outer).normalized();
    bool at_top = n.z() > 0.999;
    for (const auto& p : f.outer) at_top = at_top && std::abs(p.z() - m.height_m) < 1e-9;
    if (!at_top) continue;
    auto ring = [&](const std::vector<Eigen::Vector3d>& loop, bool ccw) {
      brep::Ring2 r;
      for (const auto& p : loop) r.push_back((T * p).head<2>());
      if ((brep::signedArea(r) > 0) != ccw) std::reverse(r.begin(), r.end());
      return r;
    };
    brep::Polygon2 poly{ring(f.outer, true), {}};
    for (const auto& h : f.holes) poly.holes.push_back(ring(h, false));
    out.push_back(std::move(poly));
  }
  return out;
}

double perimeter(const brep::Polygon2& p) {
  double len = 0;
  auto add = [&](const brep::Ring2& r) {
    for (std::size_t i = 0; i < r.size(); ++i) len += (r[(i + 1) % r.size()] - r[i]).norm();
  };
  add(p.outer);
  for (const auto& h : p.holes) add(h);
  return len;
}

// How deep two footprints interpenetrate: the common part's width, 2 · area / perimeter (a sliver
// of width w along a contact of length l has area w·l and perimeter ≈ 2·l); 0 where they only touch.
double overlapDepth(const std::vector<brep::Polygon2>& a, const std::vector<brep::Polygon2>& b) {
  double depth = 0;
  for (const auto& x : a) {
    for (const auto& y : b) {
      for (const auto& common : brep::intersect(x, y)) {
        const double area = brep::area(common), per = perimeter(common);
        if (area > 0 && per > 0) depth = std::max(depth, 2.0 * area / per);
      }
    }
  }
  return depth;
}

double ringDistance(const brep::Ring2& a, const brep::Ring2& b) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& p : a) best = std::min(best, brep::distanceToRing(p, b));
  for (const auto& p : b) best = std::min(best, brep::distanceToRing(p, a));
  return best;
}

double polygonsDistance(const std::vector<brep::Polygon2>& a, const std::vector<brep::Polygon2>& b) {
  if (overlapDepth(a, b) > 0) return 0.0;
  double best = std::numeric_limits<double>::infinity();
  for (const auto& x : a) {
    for (const auto& y : b) best = std::min(best, ringDistance(x.outer, y.outer));
  }
  return best;
}

const SceneObject* findObject(const SceneState& state, const std::string& id) {
  for (const auto& o : state.objects) {
    if (o.id == id) return &o;
  }
  return nullptr;
}

}  // namespace

std::optional<std::pair<std::size_t, std::string>> firstPlacementConflict(const SceneState& state,
                                                                          const brep::ObjectDatabase& database) {
  PlacementParams loose;
  loose.border_m = 0.0;
  loose.clearance_m = 0.0;
  for (std::size_t k = 0; k < state.objects.size(); ++k) {
    const SceneObject& o = state.objects[k];
    if (std::string why = placementConflict(state, database, o.model, o.pose, loose, o.id); !why.empty()) {
      return std::pair{k, std::move(why)};
    }
  }
  return std::nullopt;
}

std::string placementConflict(const SceneState& state, const brep::ObjectDatabase& database, const std::string& model,
                              const TablePose& pose, const PlacementParams& params, const std::string& ignore_id) {
  const brep::ObjectModel& m = database.at(model);
  const double r = m.radius_m;
  if (std::abs(pose.x_m) + r > state.table.size_x_m / 2 - params.border_m ||
      std::abs(pose.y_m) + r > state.table.size_y_m / 2 - params.border_m)
    return fmt::format("leaves the table (bounding radius {:.3f} m at ({:.3f}, {:.3f}))", r, pose.x_m, pose.y_m);
  for (const auto& o : state.objects) {
    if (o.id == ignore_id) continue;
    const brep::ObjectModel& mo = database.at(o.model);
    // Objects at different levels (one on the other's top) do not meet, whatever their footprints.
    if (std::min(pose.z_m + m.height_m, o.pose.z_m + mo.height_m) - std::max(pose.z_m, o.pose.z_m) <= 1e-9) continue;
    if (std::hypot(o.pose.x_m - pose.x_m, o.pose.y_m - pose.y_m) >= r + mo.radius_m + params.clearance_m) continue;
    // Bounding circles meet: with a clearance that is a conflict; without one, the footprints decide.
    if (params.clearance_m > 0)
      return fmt::format("comes within {:.3f} m of '{}' ({})", params.clearance_m, o.id, o.model);
    const double depth = overlapDepth(footprint(m, pose), footprint(mo, o.pose));
    if (depth > kTouchTolerance_m) return fmt::format("overlaps '{}' ({}) by {:.1f} mm", o.id, o.model, depth * 1e3);
  }
  return "";
}

bool isFree(const SceneState& state, const brep::ObjectDatabase& database, const std::string& model,
            const TablePose& pose, const PlacementParams& params, const std::string& ignore_id) {
  return placementConflict(state, database, model, pose, params, ignore_id).empty();
}

void settleStacks(SceneState& state, const brep::ObjectDatabase& database) {
  std::map<std::string, int> visiting;  // 1: being settled, 2: done
  std::function<void(SceneObject&)> settle = [&](SceneObject& o) {
    if (visiting[o.id] == 2) return;
    if (visiting[o.id] == 1) throw Error(fmt::format("scene: object '{}' stands on itself through its supports", o.id));
    visiting[o.id] = 1;
    if (o.on.empty()) {
      o.pose.z_m = 0.0;
    } else {
      SceneObject* support = nullptr;
      for (auto& x : state.objects) support = x.id == o.on ? &x : support;
      if (support == nullptr)
        throw Error(fmt::format("scene: object '{}' is on '{}', which is not in the scene", o.id, o.on));
      settle(*support);
      const brep::ObjectModel& ms = database.at(support->model);
      const auto tops = topFaces(ms, support->pose);
      if (tops.empty())
        throw Error(fmt::format("scene: object '{}' cannot stand on '{}' ({}): it has no flat top face", o.id,
                                support->id, support->model));
      o.pose.z_m = support->pose.z_m + ms.height_m;
      const auto feet = footprint(database.at(o.model), o.pose);
      double inside = 0, total = 0;
      for (const auto& f : feet) {
        total += brep::area(f);
        for (const auto& t : tops) inside += brep::totalArea(brep::intersect(f, t));
      }
      if (total <= 0 || inside < total * (1.0 - 1e-6))
        throw Error(fmt::format(
            "scene: object '{}' ({}) on '{}' ({}): its footprint is not within that one's top face ({:.0f} % "
            "of it is)",
            o.id, o.model, support->id, support->model, total > 0 ? 100.0 * inside / total : 0.0));
    }
    visiting[o.id] = 2;
  };
  for (auto& o : state.objects) settle(o);
}

double footprintDistance(const brep::ObjectDatabase& database, const SceneObject& a, const SceneObject& b) {
  return polygonsDistance(footprint(database.at(a.model), a.pose), footprint(database.at(b.model), b.pose));
}

TablePose touchingPose(const SceneState& state, const brep::ObjectDatabase& database, const std::string& model,
                       double yaw_rad, const std::string& next_to, double direction_rad, double gap_m) {
  const SceneObject* anchor = findObject(state, next_to);
  if (anchor == nullptr) throw Error(fmt::format("touching: no object '{}' in the scene", next_to));
  if (!(gap_m >= 0)) throw Error(fmt::format("touching: gap_m {} must be 0 or more", gap_m));
  const brep::ObjectModel& m = database.at(model);
  const brep::ObjectModel& ma = database.at(anchor->model);
  const Eigen::Vector2d dir(std::cos(direction_rad), std::sin(direction_rad));
  const Eigen::Vector2d centre(anchor->pose.x_m, anchor->pose.y_m);
  const auto anchor_feet = footprint(ma, anchor->pose);
  auto at = [&](double t) { return TablePose{centre.x() + t * dir.x(), centre.y() + t * dir.y(), yaw_rad, 0.0}; };
  auto distance = [&](double t) { return polygonsDistance(footprint(m, at(t)), anchor_feet); };
  // Bisection on the distance from the centre: apart at radius sum, overlapping at 0; along the ray
  // the gap grows monotonically near contact for the prisms and boxes of the database.
  double lo = 0.0, hi = m.radius_m + ma.radius_m + gap_m + 0.01;
  for (int k = 0; k < 60; ++k) {
    const double mid = 0.5 * (lo + hi);
    (distance(mid) > gap_m ? hi : lo) = mid;
  }
  return at(hi);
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

TruthScene buildTruth(const SceneState& given, const brep::ObjectDatabase& database) {
  SceneState state = given;
  settleStacks(state, database);  // stacked objects at their supports' tops, whoever built the state
  TruthScene t;
  std::vector<brep::FaceInput> faces{tableFace(state.table)};
  t.owner[0] = FaceOwner{FaceOwner::Kind::kTable, "", 0, 0};
  if (const auto conflict = firstPlacementConflict(state, database)) {
    const SceneObject& o = state.objects[conflict->first];
    throw Error(fmt::format("scene: object '{}' ({}) at ({:.3f}, {:.3f}) {}", o.id, o.model, o.pose.x_m, o.pose.y_m,
                            conflict->second));
  }
  for (std::size_t k = 0; k < state.objects.size(); ++k) {
    const SceneObject& o = state.objects[k];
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
    // A resting arm lies on the table: it cannot lie where an object stands.
    for (const auto& part : state.arm->footprint) {
      for (const auto& o : state.objects) {
        if (overlapDepth({part}, footprint(database.at(o.model), o.pose)) > kTouchTolerance_m)
          throw Error(fmt::format("scene: the resting arm lies on object '{}' ({}) at ({:.3f}, {:.3f})", o.id, o.model,
                                  o.pose.x_m, o.pose.y_m));
      }
    }
    brep::FaceId next = 900000;
    const std::size_t first_held = state.arm->faces.size() - state.arm->held_faces;
    for (std::size_t i = 0; i < state.arm->faces.size(); ++i) {
      brep::FaceInput f = state.arm->faces[i];
      // The held object's faces are the arm's (it comes and leaves with it), with their model face.
      const brep::FaceId model_face = i >= first_held && f.id ? *f.id : brep::kNoFace;
      f.id = next++;
      t.owner[*f.id] = FaceOwner{FaceOwner::Kind::kArm, "arm", 0, model_face};
      faces.push_back(std::move(f));
    }
  }
  brep::BuildParams bp;
  bp.snap_tol_m = 1e-6;  // objects stand on the table inside its face; nothing must weld across them
  t.brep = brep::BRep::build(faces, bp);
  return t;
}

}  // namespace facet::sim
