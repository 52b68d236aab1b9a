// The change script (applyChange, initialState) and the built-in scenarios: the validation
// scenarios and the evaluation scenes. The scenario files are scenario_io.cpp's.
#include "facet/sim/scenario.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "facet/core/error.hpp"

namespace facet::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

}  // namespace

bool ViewSpec::hasPose() const { return q_rad.has_value() || (eye.has_value() && target.has_value()); }

bool Expectation::empty() const {
  return removed.empty() && occluded.empty() && validated.empty() && added.empty() && !arm_added && !arm_gone &&
         !nothing_removed;
}

ArmParams Change::armParams() const {
  ArmParams p;
  p.entry_xy = arm_entry_xy;
  p.reach_xy = arm_reach_xy;
  p.height_m = arm_height_m;
  p.shape = arm_shape;
  p.resting = arm_resting;
  p.holding = arm_holding;
  return p;
}

namespace {

// The object that stands on `id`, if any: a support is neither removed nor moved from under it.
const SceneObject* standingOn(const SceneState& state, const std::string& id) {
  for (const auto& o : state.objects) {
    if (o.on == id) return &o;
  }
  return nullptr;
}

// `object` put at `pose` on `on` (empty: the table), z from its support; the state is left as it was
// on a throw.
void putDown(SceneState& state, SceneObject object, const brep::ObjectDatabase& database, const std::string& what) {
  SceneState next = state;
  bool replaced = false;
  for (auto& o : next.objects) {
    if (o.id == object.id) o = object, replaced = true;
  }
  if (!replaced) next.objects.push_back(object);
  try {
    settleStacks(next, database);
  } catch (const Error& e) {
    throw e.withContext(fmt::format("change: {}", what));
  }
  const SceneObject* placed = nullptr;
  for (const auto& o : next.objects) placed = o.id == object.id ? &o : placed;
  PlacementParams loose;
  loose.border_m = 0.0;
  loose.clearance_m = 0.0;
  if (const std::string why = placementConflict(next, database, placed->model, placed->pose, loose, placed->id);
      !why.empty())
    throw Error(fmt::format("change: {} at ({:.3f}, {:.3f}) {}", what, placed->pose.x_m, placed->pose.y_m, why));
  state = std::move(next);
}

}  // namespace

void applyChange(SceneState& state, const Change& c, const brep::ObjectDatabase& database) {
  auto find = [&](const std::string& id) {
    for (auto it = state.objects.begin(); it != state.objects.end(); ++it) {
      if (it->id == id) return it;
    }
    throw Error(fmt::format("change: no object '{}' in the scene", id));
  };
  switch (c.op) {
    case Change::Op::kRemove: {
      const auto it = find(c.object);
      if (const SceneObject* upper = standingOn(state, c.object))
        throw Error(fmt::format("change: '{}' cannot be removed: '{}' stands on it (take '{}' away first)", c.object,
                                upper->id, upper->id));
      state.objects.erase(it);
      break;
    }
    case Change::Op::kMove: {
      SceneObject moved = *find(c.object);
      if (const SceneObject* upper = standingOn(state, c.object))
        throw Error(fmt::format("change: '{}' cannot be moved: '{}' stands on it (take '{}' away first)", c.object,
                                upper->id, upper->id));
      moved.pose = c.pose;
      moved.on = c.on;
      ++moved.version;
      putDown(state, moved, database, fmt::format("moving '{}'", c.object));
      break;
    }
    case Change::Op::kAdd: {
      for (const auto& o : state.objects) {
        if (o.id == c.object) throw Error(fmt::format("change: object '{}' is already in the scene", c.object));
      }
      // A re-used id gets a new version so its new placement is told apart from the old one.
      putDown(state, {c.object, c.model, c.pose, 0, c.on}, database,
              fmt::format("adding '{}' ({})", c.object, c.model));
      break;
    }
    case Change::Op::kArm:
      state.arm = makeArm(c.armParams(), database);
      break;
  }
}

SceneState initialState(const Scenario& scenario, const brep::ObjectDatabase& database) {
  SceneState state;
  state.table = scenario.table;
  state.objects = scenario.objects;
  for (std::size_t i = 0; i < state.objects.size(); ++i) {
    if (!database.find(state.objects[i].model))
      throw Error(fmt::format("{}: objects[{}] '{}': model '{}' is not in the object database", scenario.name, i,
                              state.objects[i].id, state.objects[i].model));
  }
  try {
    settleStacks(state, database);
  } catch (const Error& e) {
    throw e.withContext(scenario.name);
  }
  if (const auto conflict = firstPlacementConflict(state, database)) {
    const SceneObject& o = state.objects[conflict->first];
    throw Error(
        fmt::format("{}: objects[{}] '{}' ({}) {}", scenario.name, conflict->first, o.id, o.model, conflict->second));
  }
  return state;
}

std::vector<ViewSpec> standardViews() {
  auto v = [](const char* label, Eigen::Vector3d eye, Eigen::Vector3d target) {
    ViewSpec s;
    s.label = label;
    s.eye = eye;
    s.target = target;
    return s;
  };
  return {
      v("front", {0.0, -0.30, 0.45}, {0.0, 0.15, 0.0}),       v("left", {-0.40, -0.35, 0.45}, {0.05, 0.08, 0.0}),
      v("right", {0.40, -0.35, 0.45}, {-0.05, 0.08, 0.0}),    v("top", {0.0, -0.25, 0.65}, {0.0, 0.10, 0.0}),
      v("left_far", {-0.35, -0.05, 0.50}, {0.10, 0.10, 0.0}), v("right_far", {0.35, -0.05, 0.50}, {-0.10, 0.10, 0.0})};
}

namespace {

ViewSpec view(const ViewSpec& base, std::vector<Change> changes = {}, Expectation expect = {}) {
  ViewSpec v = base;
  v.changes = std::move(changes);
  v.expect = std::move(expect);
  return v;
}

SceneObject obj(const char* id, const char* model, double x, double y, double yaw_deg) {
  return {id, model, {x, y, yaw_deg * kDeg}, 0};
}

Change remove(const char* id) {
  Change c;
  c.op = Change::Op::kRemove;
  c.object = id;
  return c;
}

Change add(const char* id, const char* model, double x, double y, double yaw_deg) {
  Change c;
  c.op = Change::Op::kAdd;
  c.object = id;
  c.model = model;
  c.pose = {x, y, yaw_deg * kDeg};
  return c;
}

Change move(const char* id, double x, double y, double yaw_deg) {
  Change c;
  c.op = Change::Op::kMove;
  c.object = id;
  c.pose = {x, y, yaw_deg * kDeg};
  return c;
}

Change arm(Eigen::Vector2d entry, Eigen::Vector2d reach, double height_m) {
  Change c;
  c.op = Change::Op::kArm;
  c.arm_entry_xy = entry;
  c.arm_reach_xy = reach;
  c.arm_height_m = height_m;
  return c;
}

}  // namespace

std::vector<Scenario> validationScenarios() {
  const auto views = standardViews();
  const ViewSpec& front = views[0];
  const ViewSpec& left = views[1];
  const ViewSpec& right = views[2];
  std::vector<Scenario> out;
  {
    Scenario s;
    s.name = "unwanted_signal";
    s.description =
        "A human arm reaches in over the right table edge in the first view and is gone in the second, "
        "taken from the same pose: its faces are added, then found removed and deleted.";
    s.objects = {obj("a", "l_block", -0.15, 0.05, 20), obj("b", "hex_prism", 0.18, 0.10, 0)};
    Expectation e0;
    e0.arm_added = true;
    Expectation e1;
    e1.arm_gone = true;
    e1.validated = {"a"};
    s.views = {view(front, {arm({0.62, -0.05}, {0.12, 0.05}, 0.14)}, e0), view(front, {}, e1)};
    out.push_back(s);
  }
  {
    Scenario s;
    s.name = "removed";
    s.description =
        "Two objects are reconstructed and recognised; one is taken away while the robot moves to the "
        "next view: its faces are removed (whole object, by its hypothesis), the other is validated.";
    s.objects = {obj("a", "box_flat", -0.12, 0.05, 15), obj("b", "t_block", 0.15, 0.08, -30)};
    Expectation e1;
    e1.removed = {"a"};
    e1.validated = {"b"};
    s.views = {view(front), view(right, {remove("a")}, e1)};
    out.push_back(s);
  }
  {
    Scenario s;
    s.name = "occluded_then_removed";
    s.description =
        "One object is seen; it is taken away and a board and a prism are put down, the board in front of "
        "where it stood. From the same pose it is occluded and kept; a view from the right then finds it removed.";
    s.objects = {obj("a", "cube_60", -0.05, 0.25, 0)};
    Expectation e1;
    e1.occluded = {"a"};
    e1.added = {"b", "c"};
    Expectation e2;
    e2.removed = {"a"};
    e2.validated = {"c"};
    ViewSpec low;
    low.label = "front_low";
    low.eye = Eigen::Vector3d(0.0, -0.28, 0.42);
    low.target = Eigen::Vector3d(0.0, 0.22, 0.0);
    ViewSpec side;
    side.label = "right_side";
    side.eye = Eigen::Vector3d(0.35, 0.05, 0.50);
    side.target = Eigen::Vector3d(-0.05, 0.25, 0.0);
    s.views = {view(low),
               view(low, {remove("a"), add("b", "panel", -0.10, 0.17, 0), add("c", "hex_prism", -0.30, 0.10, 0)}, e1),
               view(side, {}, e2)};
    out.push_back(s);
  }
  {
    Scenario s;
    s.name = "added";
    s.description =
        "An object is put on the table between two views: its faces are added, the other object's "
        "faces validated.";
    s.objects = {obj("a", "u_block", -0.15, 0.05, 10)};
    Expectation e1;
    e1.added = {"b"};
    e1.validated = {"a"};
    s.views = {view(front), view(left, {add("b", "frame_square", 0.15, 0.05, 25)}, e1)};
    out.push_back(s);
  }
  {
    Scenario s;
    s.name = "validated";
    s.description =
        "Nothing changes between two views from different poses: every object's faces are validated and "
        "nothing is removed.";
    s.objects = {obj("a", "cross", -0.18, 0.05, 10), obj("b", "prism_12", 0.0, 0.15, 0),
                 obj("c", "wedge", 0.2, 0.0, 60)};
    Expectation e1;
    e1.validated = {"a", "b", "c"};
    e1.nothing_removed = true;
    s.views = {view(front), view(left, {}, e1)};
    out.push_back(s);
  }
  return out;
}

namespace {

// The curved objects of the evaluation scenes: which model, the view before which it is added (0:
// there from the start), moved (-1: never) or removed (-1: never). Scene eval_1 stays polyhedral,
// the paper's setup.
struct CurvedPlan {
  const char* id;
  const char* model;
  int added_before_view;
  int moved_before_view;
  int removed_before_view;
};

std::vector<CurvedPlan> curvedPlan(int index) {
  switch (index) {
    case 1:
      return {{"c0", "mug", 0, 2, -1}};  // a mug moved (and turned)
    case 2:
      return {{"c0", "can", 0, -1, -1}, {"c1", "bowl", 3, -1, -1}};  // a can kept, a bowl put down
    case 3:
      return {{"c0", "bowl", 0, -1, 4}, {"c1", "can", 0, -1, -1}};  // a bowl taken away, a can kept
    case 4:
      return {{"c0", "mug", 0, -1, -1}, {"c1", "can", 0, 3, -1}};  // a mug kept, a can moved
    default:
      return {};
  }
}

// Puts the curved objects of `index` into the scene, clear of every placement any object has at any
// time of the scene (so the random script before stays valid as it is), with their changes appended
// to the views' change lists. An object for which no free pose is found is left out.
void addCurvedObjects(Scenario& s, int index, const brep::ObjectDatabase& database, std::uint64_t layout_seed) {
  const auto plan = curvedPlan(index);
  if (plan.empty()) return;
  SceneState all;  // every placement ever, under distinct ids
  all.table = s.table;
  all.objects = s.objects;
  for (std::size_t k = 0; k < s.views.size(); ++k) {
    for (const auto& c : s.views[k].changes) {
      if (c.op == Change::Op::kMove || c.op == Change::Op::kAdd) {
        std::string model = c.model;
        for (const auto& o : all.objects) model = c.op == Change::Op::kMove && o.id == c.object ? o.model : model;
        all.objects.push_back({fmt::format("{}@{}", c.object, k), model, c.pose, 0});
      }
    }
  }
  std::mt19937_64 rng(layout_seed * 15485863 + static_cast<std::uint64_t>(index));
  // The random objects fill the usual region; the curved ones may come a little closer and a little
  // further out (still well inside the views and the table), or most would find no room.
  PlacementParams room;
  room.clearance_m = 0.01;
  room.region_min = {-0.45, -0.15};
  room.region_max = {0.45, 0.32};
  room.attempts = 4000;
  for (const auto& cp : plan) {
    const auto pose = freePose(all, database, cp.model, rng(), room);
    if (!pose) continue;
    all.objects.push_back({cp.id, cp.model, *pose, 0});
    if (cp.added_before_view == 0) {
      s.objects.push_back({cp.id, cp.model, *pose, 0});
    } else {
      s.views[static_cast<std::size_t>(cp.added_before_view)].changes.push_back(
          add(cp.id, cp.model, pose->x_m, pose->y_m, pose->yaw_rad / kDeg));
    }
    if (cp.moved_before_view > 0) {
      // Moved elsewhere and turned by a quarter turn or more, so the handle and the facets face anew.
      std::optional<TablePose> to;
      for (int attempt = 0; attempt < 50 && !to; ++attempt) {  // a real move: 10 cm or more
        to = freePose(all, database, cp.model, rng(), room, cp.id);
        if (to && std::hypot(to->x_m - pose->x_m, to->y_m - pose->y_m) < 0.10) to.reset();
      }
      if (to)
        to->yaw_rad =
            pose->yaw_rad + (90.0 + 90.0 * static_cast<double>(rng() % 2)) * kDeg;  // yaw: circles do not care
      if (to) {
        all.objects.push_back({fmt::format("{}@move", cp.id), cp.model, *to, 0});
        s.views[static_cast<std::size_t>(cp.moved_before_view)].changes.push_back(
            move(cp.id, to->x_m, to->y_m, to->yaw_rad / kDeg));
      }
    }
    if (cp.removed_before_view > 0)
      s.views[static_cast<std::size_t>(cp.removed_before_view)].changes.push_back(remove(cp.id));
  }
  s.description += " Curved objects (can, mug, bowl) among them.";
}

}  // namespace

namespace {

// Objects put down touching one of the layout (0–2 mm) and stacked on one's flat top, drawn from
// `rng`; models not yet in the scene. What does not fit after a few draws is left out.
void addContacts(Scenario& s, const brep::ObjectDatabase& database, const EvaluationSceneOptions& options,
                 std::mt19937_64& rng) {
  SceneState state;
  state.table = s.table;
  state.objects = s.objects;
  auto unusedModel = [&]() -> std::string {
    std::vector<std::string> free;
    for (const auto& m : database) {
      bool used = false;
      for (const auto& o : state.objects) used = used || o.model == m.name;
      if (!used) free.push_back(m.name);
    }
    return free.empty() ? std::string() : free[rng() % free.size()];
  };
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  PlacementParams on_table;
  on_table.clearance_m = 0.0;
  const std::size_t layout = state.objects.size();
  for (int t = 0; t < options.touching_pairs; ++t) {
    for (int attempt = 0; attempt < 30; ++attempt) {
      const SceneObject anchor = state.objects[rng() % layout];
      const std::string model = unusedModel();
      if (model.empty() || !anchor.on.empty()) continue;
      // Turned like its neighbour or a quarter turn from it, so walls face each other flush.
      const double yaw = anchor.pose.yaw_rad + (rng() % 2 == 0 ? 0.0 : std::numbers::pi / 2);
      const double direction = 2 * std::numbers::pi * unit(rng);
      const double gap = 0.002 * unit(rng);
      const TablePose pose = touchingPose(state, database, model, yaw, anchor.id, direction, gap);
      if (!isFree(state, database, model, pose, on_table)) continue;
      state.objects.push_back({fmt::format("t{}", t), model, pose, 0, ""});
      break;
    }
  }
  for (int k = 0; k < options.stacks; ++k) {
    for (int attempt = 0; attempt < 30; ++attempt) {
      const SceneObject support = state.objects[rng() % state.objects.size()];
      const std::string model = unusedModel();
      if (model.empty()) continue;
      SceneState next = state;
      next.objects.push_back({fmt::format("s{}", k),
                              model,
                              {support.pose.x_m, support.pose.y_m, 2 * std::numbers::pi * unit(rng)},
                              0,
                              support.id});
      try {
        settleStacks(next, database);
      } catch (const Error&) {
        continue;  // not on a flat top large enough
      }
      on_table.border_m = 0.0;
      if (!isFree(next, database, model, next.objects.back().pose, on_table, next.objects.back().id)) continue;
      state = std::move(next);
      break;
    }
  }
  for (std::size_t i = layout; i < state.objects.size(); ++i) {
    SceneObject o = state.objects[i];
    o.pose.z_m = 0.0;  // the file keeps "on"; z comes from the support
    s.objects.push_back(o);
  }
  if (state.objects.size() > layout) s.description += " Objects touching (0-2 mm) and stacked among them.";
}

// The round arm of view 1, resting and holding as drawn; a resting arm that would lie on an object
// of that view's scene floats instead (at its drawn height).
void roundArm(Scenario& s, const brep::ObjectDatabase& database, std::mt19937_64& rng) {
  for (auto& c : s.views[1].changes) {
    if (c.op != Change::Op::kArm) continue;
    c.arm_shape = ArmShape::kRound;
    c.arm_resting = rng() % 2 == 0;
    if (rng() % 2 == 0) {
      std::vector<std::string> small;
      for (const auto& m : database) {
        if (m.radius_m <= 0.05 && m.height_m <= 0.08) small.push_back(m.name);
      }
      if (!small.empty()) c.arm_holding = small[rng() % small.size()];
    }
    if (!c.arm_resting) continue;
    // Lying on the table it reaches only as far as it is clear of the objects: shorter and shorter.
    const Eigen::Vector2d entry = c.arm_entry_xy, reach = c.arm_reach_xy;
    bool clear = false;
    for (double t = 1.0; t > 0.25 && !clear; t -= 0.05) {
      c.arm_reach_xy = entry + t * (reach - entry);
      if ((c.arm_reach_xy - entry).norm() <= 0.16) break;
      try {
        SceneState state = initialState(s, database);
        for (const auto& x : s.views[0].changes) applyChange(state, x, database);
        for (const auto& x : s.views[1].changes) applyChange(state, x, database);
        (void)buildTruth(state, database);
        clear = true;
      } catch (const Error&) {}
    }
    if (!clear) {
      c.arm_resting = false;
      c.arm_reach_xy = reach;
    }
  }
}

}  // namespace

Scenario evaluationScene(int index, const brep::ObjectDatabase& all_models, std::uint64_t layout_seed,
                         const EvaluationSceneOptions& options) {
  if (index < 0 || index > 4) throw Error(fmt::format("evaluation scene {}: there are five (0..4)", index));
  // The random layout and script draw from the polyhedral objects only: the scenes are what they
  // were before the curved objects joined the database, and those are put in afterwards.
  brep::ObjectDatabase database;
  for (const auto& m : all_models) {
    if (!m.curved) database.add(m);
  }
  Scenario s;
  s.name = fmt::format("eval_{}", index + 1);
  s.description = "Evaluation scene: objects moved, removed, added, and an arm, between six views (paper 4.1).";
  const int count = 6 + index % 3;
  s.objects = randomObjects(database, count, layout_seed * 7919 + static_cast<std::uint64_t>(index), s.table);
  // The options draw from their own stream: without them the scene is what it always was.
  std::mt19937_64 option_rng(layout_seed * 2654435761u + static_cast<std::uint64_t>(index) + 17);
  if (options.touching_pairs > 0 || options.stacks > 0) addContacts(s, database, options, option_rng);
  std::mt19937_64 rng(layout_seed * 104729 + static_cast<std::uint64_t>(index));
  const auto views = standardViews();
  // View order: a tour around the near half; the scene is changed between views.
  const int order[6] = {0, 1, 2, 3, 4, 5};
  SceneState state;
  state = initialState(s, database);
  std::vector<std::string> unused;
  for (const auto& m : database) {
    bool used = false;
    for (const auto& o : state.objects) used = used || o.model == m.name;
    if (!used) unused.push_back(m.name);
  }
  std::shuffle(unused.begin(), unused.end(), rng);
  int next_new = 0;
  auto pickObject = [&]() -> std::string {  // never a support: the scene refuses to move or remove one
    std::vector<const SceneObject*> free;
    for (const auto& o : state.objects) {
      const bool support =
          std::any_of(state.objects.begin(), state.objects.end(), [&](const SceneObject& x) { return x.on == o.id; });
      if (!support) free.push_back(&o);
    }
    std::uniform_int_distribution<std::size_t> u(0, free.size() - 1);
    return free[u(rng)]->id;
  };
  for (int k = 0; k < 6; ++k) {
    ViewSpec v = views[static_cast<std::size_t>(order[k])];
    std::vector<Change> changes;
    if (k == 1) {
      const double side = (index % 2 == 0) ? 1.0 : -1.0;
      changes.push_back(arm({side * 0.62, -0.05 + 0.05 * index}, {side * 0.10, 0.05}, 0.13 + 0.01 * index));
    }
    if (k == 2) {  // the arm has left; an object is moved
      const std::string id = pickObject();
      const SceneObject* o = nullptr;
      for (const auto& x : state.objects) o = x.id == id ? &x : o;
      if (auto p = freePose(state, database, o->model, rng(), {}, id)) {
        Change c = move(id.c_str(), p->x_m, p->y_m, p->yaw_rad / kDeg);
        changes.push_back(c);
      }
    }
    if (k == 3 || k == 4) {  // one object taken away, a new one put down
      changes.push_back(remove(pickObject().c_str()));
      applyChange(state, changes.back(), database);
      const std::string model = unused[static_cast<std::size_t>(next_new) % unused.size()];
      if (auto p = freePose(state, database, model, rng())) {
        const std::string id = fmt::format("n{}", next_new);
        changes.push_back(add(id.c_str(), model.c_str(), p->x_m, p->y_m, p->yaw_rad / kDeg));
      }
      ++next_new;
      for (std::size_t c = 1; c < changes.size(); ++c) applyChange(state, changes[c], database);
      v.changes = changes;
      s.views.push_back(v);
      continue;
    }
    for (const auto& c : changes) {
      if (c.op != Change::Op::kArm) applyChange(state, c, database);
    }
    state.arm.reset();
    v.changes = changes;
    s.views.push_back(v);
  }
  addCurvedObjects(s, index, all_models, layout_seed);
  if (options.arm_shape == ArmShape::kRound) roundArm(s, all_models, option_rng);
  return s;
}

}  // namespace facet::sim
