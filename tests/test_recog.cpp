// The recogniser: symmetry groups, each database model alone at random poses, cluttered scenes with
// occlusion, scenes without a known object, and bad input. The scenes are simulated N10 views,
// reconstructed (the recogniser never sees the truth; the tests score against it).
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <random>

#include "facet/brep/geometry.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/core/error.hpp"
#include "facet/recog/recognizer.hpp"
#include "facet/scene/projection.hpp"
#include "facet/sensor/camera.hpp"
#include "facet/sim/objects.hpp"
#include "facet/sim/recognizer.hpp"
#include "facet/sim/recog_scene.hpp"
#include "test_util.hpp"

using namespace facet;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// Under the sanitizers (5-10x slower) the per-model sweeps take every third model and one trial;
// the release build runs them whole.
#ifdef FACET_SANITIZED
constexpr std::size_t kModelStep = 3;
constexpr int kTrials = 1;
#else
constexpr std::size_t kModelStep = 1;
constexpr int kTrials = 2;
#endif

const brep::ObjectDatabase& polyhedral() {
  static const brep::ObjectDatabase db = [] {
    brep::ObjectDatabase out;
    for (const auto& m : sim::builtinObjects()) {
      if (!m.curved) out.add(m);
    }
    return out;
  }();
  return db;
}

sim::SimulatedN10& simSensor() {
  static sim::SimulatedN10 s(sim::nominalSimSensor(), gpu::ProjectorOptions{.backend = gpu::Backend::kCpu});
  return s;
}

const recog::Recognizer& recognizer() {
  static const recog::Recognizer r(polyhedral());
  return r;
}

// φ(scene) from the simulated sensor at T_world_cam (the CPU reference), and the view evidence it
// gives the recogniser (the projection must outlive the evidence).
scene::Projection projectedFrom(const brep::BRep& scene, const Eigen::Isometry3d& T_world_cam) {
  static const auto projector = gpu::makeProjector({.backend = gpu::Backend::kCpu});
  const auto& sensor = simSensor().config().sensor;
  return projector->project(scene, sensor.camera, T_world_cam, sensor.limits);
}
recog::ViewEvidence evidenceOf(const scene::Projection& current, const Eigen::Isometry3d& T_world_cam) {
  return {&current, simSensor().config().sensor.camera.left, T_world_cam};
}

// What the tracker's stage has: the view's projection φ(C) and a projector to render placed models.
std::vector<recog::Recognition> recognizeInView(const recog::Recognizer& rec, const sim::SceneView& v) {
  const scene::Projection current = projectedFrom(v.reconstruction.brep, v.T_world_cam);
  const recog::ViewEvidence view = evidenceOf(current, v.T_world_cam);
  return rec.recognize(v.reconstruction.brep, std::nullopt, &view);
}

struct Scored {
  int right = 0, wrong = 0;
  int wrong_model = 0;  // no present placement of its model at all (a mistaken identity)
  std::vector<std::string> lines;
};

// Each hypothesis against the placements: right when the model matches one within 5 mm and 3°.
Scored score(const std::vector<recog::Recognition>& found, const sim::SceneState& state, const brep::ObjectDatabase& db,
             const recog::Recognizer& rec) {
  Scored s;
  for (const auto& r : found) {
    bool right = false, model_present = false;
    for (const auto& o : state.objects) {
      if (o.model != r.hypothesis.model) continue;
      model_present = true;
      const auto e = recog::poseError(r.hypothesis.T_world_model, sim::place(o, db).T_world_object,
                                      rec.symmetries(o.model), rec.referencePoint(o.model));
      right = right || (e.translation_m <= 0.005 && e.rotation_rad <= 3 * kDeg);
      s.lines.push_back(fmt::format("{} vs {}: {:.1f} mm {:.2f} deg, coverage {:.2f}", r.hypothesis.model, o.id,
                                    1e3 * e.translation_m, e.rotation_rad / kDeg, r.score.coverage));
    }
    if (!right)
      s.lines.push_back(fmt::format("wrong: {} coverage {:.2f} faces {}", r.hypothesis.model, r.score.coverage,
                                    r.score.explained_model_faces));
    (right ? s.right : s.wrong) += 1;
    s.wrong_model += model_present ? 0 : 1;
  }
  return s;
}

// Recognisable: at least 30 % of the placement's non-bottom area is in the scene (η-matched faces).
bool recognisable(const sim::SceneObject& o, const brep::BRep& scene, const brep::ObjectDatabase& db) {
  const sim::ObjectMatch m = sim::matchObject(sim::place(o, db), scene, scene::CorrespondenceParams{});
  return m.matched_area_m2 >= 0.3 * m.total_area_m2;
}

// The working surface of the hand-made scenes below: 0.8 m square in z = 0.
brep::FaceInput workingSurface() {
  brep::FaceInput table;
  table.working_surface = true;
  table.outer = {{-0.4, -0.4, 0.0}, {0.4, -0.4, 0.0}, {0.4, 0.4, 0.0}, {-0.4, 0.4, 0.0}};
  table.plane = brep::Plane{Eigen::Vector3d::UnitZ(), 0.0};
  return table;
}

}  // namespace

TEST(RecogSymmetry, GroupsOfTheDatabaseModels) {
  const auto& db = polyhedral();
  auto order = [&](const char* name) { return recog::symmetryGroup(db.at(name).brep).size(); };
  EXPECT_EQ(order("cube_60"), 24u);
  EXPECT_EQ(order("box_flat"), 4u);
  EXPECT_EQ(order("hex_prism"), 12u);
  EXPECT_EQ(order("l_block"), 1u);
  EXPECT_EQ(order("t_block"), 2u);  // a half turn about the T's axis (its mirror plane times the extrusion's)
  EXPECT_EQ(order("wedge"), 1u);
  for (const auto& m : db) {
    for (const auto& S : recog::symmetryGroup(m.brep)) {
      EXPECT_NEAR(S.linear().determinant(), 1.0, 1e-9) << m.name;
    }
  }
}

// Every model alone on the table at two random poses, each seen once from a different side. A
// hypothesis is right when model and pose (modulo symmetry) are within 5 mm and 3° of the truth.
TEST(RecogAlone, EachModelAtRandomPosesIsRecognisedOnce) {
  const auto& db = polyhedral();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> yaw(-3.14159, 3.14159), xy(-0.08, 0.08);
  const auto views = sim::viewsAround(3);
  int right = 0, recognisable_views = 0, wrong = 0;
  for (std::size_t k = 0; k < db.size(); k += kModelStep) {
    for (int trial = 0; trial < kTrials; ++trial) {
      sim::SceneState state;
      state.objects.push_back({"o", db[k].name, {xy(rng), 0.08 + xy(rng), yaw(rng)}, 0});
      const auto v = sim::captureView(state, db, simSensor(), views[static_cast<std::size_t>(trial)], 100 * k + trial);
      const auto found = recognizeInView(recognizer(), v);
      const Scored s = score(found, state, db, recognizer());
      wrong += s.wrong;
      EXPECT_EQ(s.wrong_model, 0) << db[k].name << " trial " << trial << ":\n"
                                  << fmt::format("{}", fmt::join(s.lines, "\n"));
      EXPECT_LE(found.size(), 1u) << db[k].name << " trial " << trial;
      if (!recognisable(state.objects[0], v.reconstruction.brep, db)) continue;
      ++recognisable_views;
      right += s.right;
      if (s.right != 1) fmt::print("missed {} (trial {}): {}\n", db[k].name, trial, fmt::join(s.lines, "; "));
    }
  }
  fmt::print("alone: {} of {} recognisable placements right, {} hypotheses with the pose off\n", right,
             recognisable_views, wrong);
  EXPECT_LE(wrong, 1);
  EXPECT_GE(recognisable_views, static_cast<int>(0.8 * kTrials * static_cast<double>(db.size() / kModelStep)));
  // Measured: 43 of 45 (96 %); both misses are prism_28 (28 narrow facets the reconstruction merges:
  // its yaw comes out 4° off, or it is not found).
  EXPECT_GE(right, static_cast<int>(std::ceil(0.9 * recognisable_views)));
}

// Cluttered tables: 6 objects each, seen from two sides, so objects hide parts of each other. At most
// one mistaken identity over the 12 views, at most 5 % of the hypotheses with the pose off, and most
// recognisable placements found.
TEST(RecogClutter, SixObjectsWithOcclusion) {
  const auto& db = polyhedral();
  const auto views = sim::viewsAround(4, -0.5 * 3.14159265358979323846, 0.7, 0.7);
  int right = 0, recognisable_count = 0, wrong = 0, wrong_model = 0, hypotheses = 0;
  double ms = 0.0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    sim::SceneState state;
    state.objects = sim::randomObjects(db, 6, seed);
    for (int k = 0; k < 2; ++k) {
      const auto v = sim::captureView(state, db, simSensor(), views[static_cast<std::size_t>(2 * k)], 17 * seed + k);
      const auto t0 = std::chrono::steady_clock::now();
      const auto found = recognizeInView(recognizer(), v);
      ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      const Scored s = score(found, state, db, recognizer());
      hypotheses += static_cast<int>(found.size());
      wrong += s.wrong;
      wrong_model += s.wrong_model;
      if (s.wrong_model > 0)
        fmt::print("clutter: mistaken identity, seed {} view {}:\n{}\n", seed, k, fmt::join(s.lines, "\n"));
      for (const auto& o : state.objects) {
        if (!recognisable(o, v.reconstruction.brep, db)) continue;
        ++recognisable_count;
        const bool found_it = std::any_of(found.begin(), found.end(), [&](const recog::Recognition& r) {
          if (r.hypothesis.model != o.model) return false;
          const auto e = recog::poseError(r.hypothesis.T_world_model, sim::place(o, db).T_world_object,
                                          recognizer().symmetries(o.model), recognizer().referencePoint(o.model));
          return e.translation_m <= 0.005 && e.rotation_rad <= 3 * kDeg;
        });
        right += found_it ? 1 : 0;
        if (!found_it) fmt::print("clutter: missed {} ({}) seed {} view {}\n", o.id, o.model, seed, k);
      }
    }
  }
  fmt::print(
      "clutter: {} of {} recognisable placements right; {} hypotheses, {} with the pose off, {} mistaken; {:.1f} ms "
      "per view\n",
      right, recognisable_count, hypotheses, wrong, wrong_model, ms / 12);
  EXPECT_GE(recognisable_count, 30);
  // Measured: 45 of 50 (90 %), 39 before the view confirmed hypotheses at lower coverage
  // (min_coverage_seen), 36 before coverage counted the border each reconstructed face lost. The
  // lower coverage costs one mistaken identity (an L block on a block with a slot that the scene shows
  // two faces of), where there was none; the bounds hold both.
  EXPECT_GE(right, static_cast<int>(std::ceil(0.85 * recognisable_count)));
  EXPECT_LE(wrong_model, 1);
  EXPECT_LE(wrong, hypotheses / 20);
}

// A symmetric model at a yaw past its symmetry: any equivalent pose is right, and the reported one
// maps the model onto the truth (every placed vertex lands on a true vertex).
TEST(RecogSymmetry, SymmetricModelsGiveAnEquivalentPose) {
  const auto& db = polyhedral();
  const auto views = sim::viewsAround(3);
  for (const char* name : {"cube_60", "hex_prism", "cross", "box_flat"}) {
    sim::SceneState state;
    state.objects.push_back({"o", name, {0.02, 0.1, 2.3}, 0});
    const auto v = sim::captureView(state, db, simSensor(), views[0], 5);
    const auto found = recognizeInView(recognizer(), v);
    ASSERT_EQ(found.size(), 1u) << name;
    EXPECT_EQ(found[0].hypothesis.model, name);
    const Eigen::Isometry3d truth = sim::place(state.objects[0], db).T_world_object;
    const auto e = recog::poseError(found[0].hypothesis.T_world_model, truth, recognizer().symmetries(name),
                                    recognizer().referencePoint(name));
    EXPECT_LE(e.translation_m, 0.005) << name;
    EXPECT_LE(e.rotation_rad, 3 * kDeg) << name;
    double worst = 0.0;
    for (const auto& p : db.at(name).brep.vertices()) {
      const Eigen::Vector3d x = found[0].hypothesis.T_world_model * p.position;
      double nearest = 1e9;
      for (const auto& q : db.at(name).brep.vertices()) nearest = std::min(nearest, (truth * q.position - x).norm());
      worst = std::max(worst, nearest);
    }
    EXPECT_LT(worst, 0.008) << name << ": the reported pose does not map the model onto itself";
  }
}

// An empty table, and a table with objects whose models the database lacks: no hypothesis.
TEST(RecogNegative, NoKnownObjectGivesNoHypothesis) {
  const auto& db = polyhedral();
  const auto views = sim::viewsAround(3);
  sim::SceneState empty;
  EXPECT_TRUE(
      recognizer().recognize(sim::captureView(empty, db, simSensor(), views[0], 3).reconstruction.brep).empty());
  // The three curved objects (can, mug, bowl) are not in the polyhedral database.
  const brep::ObjectDatabase all = sim::builtinObjects();
  sim::SceneState curved;
  curved.objects = {
      {"a", "can", {-0.15, 0.1, 0.3}, 0}, {"b", "mug", {0.0, 0.12, 1.1}, 0}, {"c", "bowl", {0.17, 0.08, 0}, 0}};
  for (std::size_t k = 0; k < 2; ++k) {
    const auto found = recognizeInView(recognizer(), sim::captureView(curved, all, simSensor(), views[k], 11 + k));
    for (const auto& r : found)
      ADD_FAILURE() << "view " << k << ": " << r.hypothesis.model << " in a scene of curved objects";
  }
}

// Each model left out of the database in turn: what is on the table is not taken for another model.
TEST(RecogNegative, AModelAbsentFromTheDatabaseIsNotMistakenForAPresentOne) {
  const auto& db = polyhedral();
  const auto views = sim::viewsAround(3);
  int mistaken = 0;
  for (std::size_t k = 0; k < db.size(); k += kModelStep) {
    brep::ObjectDatabase without;
    for (const auto& m : db) {
      if (m.name != db[k].name) without.add(m);
    }
    const recog::Recognizer rec(without);
    sim::SceneState state;
    state.objects.push_back({"o", db[k].name, {0.01, 0.09, 0.4 + 0.7 * static_cast<double>(k)}, 0});
    for (std::size_t view = 0; view < 2; ++view) {
      const auto found = recognizeInView(rec, sim::captureView(state, db, simSensor(), views[view], 31 * k + view));
      for (const auto& r : found) {
        ++mistaken;
        fmt::print("{} (absent) taken for {} (coverage {:.2f}, {} faces)\n", db[k].name, r.hypothesis.model,
                   r.score.coverage, r.score.explained_model_faces);
      }
    }
  }
  // Measured: 1 of 50 views (t_block, absent, read as tri_prism from a view of its top and one side).
  EXPECT_LE(mistaken, 1);
}

TEST(RecogInput, BadInputGetsAClearError) {
  using facet::testing::errorOf;
  EXPECT_NE(errorOf([] { recog::Recognizer r{brep::ObjectDatabase{}}; }).find("object database is empty"),
            std::string::npos);
  // A model that is not closed: a box without its top.
  auto faces = brep::shapes::box({0.1, 0.1, 0.1});
  faces.erase(std::remove_if(faces.begin(), faces.end(),
                             [](const brep::FaceInput& f) { return f.plane && f.plane->normal.z() > 0.9; }),
              faces.end());
  brep::ObjectDatabase open_db;
  open_db.add(brep::ObjectModel::fromBRep("open_box", brep::BRep::build(faces)));
  try {
    recog::Recognizer r(open_db);
    ADD_FAILURE() << "an open model was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidModel);
    EXPECT_NE(std::string(e.what()).find("'open_box' is not closed"), std::string::npos) << e.what();
  }
  recog::RecognizerParams bad;
  bad.plane_distance_max_m = -1.0;
  EXPECT_NE(errorOf([&] { recog::Recognizer r(polyhedral(), bad); }).find("tolerance"), std::string::npos);
}

// Over views: a kept hypothesis keeps its ID and counts views; once its object's faces are gone from
// the scene, it goes.
TEST(RecogTrack, KeepsIdsAcrossViewsAndDropsAGoneObject) {
  const auto& db = polyhedral();
  const auto views = sim::viewsAround(3);
  recog::Recognizer rec(db);
  sim::SceneState state;
  state.objects = {{"a", "box_flat", {-0.12, 0.1, 0.4}, 0}, {"b", "hex_prism", {0.12, 0.08, 0}, 0}};
  const auto first = rec.track(sim::captureView(state, db, simSensor(), views[0], 1).reconstruction.brep);
  ASSERT_EQ(first.size(), 2u);
  const auto second = rec.track(sim::captureView(state, db, simSensor(), views[0], 2).reconstruction.brep);
  ASSERT_EQ(second.size(), 2u);
  for (const auto& r : second) {
    EXPECT_EQ(r.views, 2) << r.hypothesis.model;
    EXPECT_TRUE(std::any_of(first.begin(), first.end(), [&](const recog::Recognition& f) {
      return f.hypothesis.id == r.hypothesis.id && f.hypothesis.model == r.hypothesis.model;
    }));
  }
  state.objects.pop_back();  // the prism is taken away
  const auto third = rec.track(sim::captureView(state, db, simSensor(), views[0], 3).reconstruction.brep);
  ASSERT_EQ(third.size(), 1u);
  EXPECT_EQ(third[0].hypothesis.model, "box_flat");
  EXPECT_EQ(third[0].views, 3);
}

// A wall the camera sees at 84° incidence is one the reconstruction drops; φ(C) then shows what lies
// behind it. A tall box seen from its front with that wall missing from the scene must still be
// recognised: the see-through check skips samples seen beyond see_through_incidence_max_rad (70°).
// Looked up at every facing sample (90°), the missing wall reads as seen through.
TEST(RecogSeeThrough, AWallSeenTooObliquelyToBeReconstructedIsNotSeenThrough) {
  const auto& db = polyhedral();
  sim::SceneState state;
  state.objects = {{"a", "box_tall", {0.0, 0.0, 0.0}, 0}};
  const sim::PlacedObject placed = sim::place(state.objects[0], db);
  std::vector<brep::FaceInput> inputs;
  for (auto f : placed.faces_world.faceInputs()) {
    const Eigen::Vector3d n = f.plane ? f.plane->normal : brep::newellNormal(f.outer);
    if (n.x() > 0.9) continue;  // the +x wall, seen at 84°
    f.id.reset();
    inputs.push_back(std::move(f));
  }
  ASSERT_EQ(inputs.size(), 4u) << "the top and three walls";
  inputs.push_back(workingSurface());
  const brep::BRep scene = brep::BRep::build(inputs);
  const Eigen::Vector3d eye(0.1, -0.6, 0.45), wall(0.03, 0.0, 0.08);
  ASSERT_NEAR(std::acos((eye - wall).normalized().x()) / kDeg, 84.0, 1.0);
  const Eigen::Isometry3d T_world_cam = sensor::lookAt(eye, Eigen::Vector3d(0.0, 0.0, 0.08));
  const scene::Projection current = projectedFrom(scene, T_world_cam);
  const recog::ViewEvidence view = evidenceOf(current, T_world_cam);

  const auto found = recognizer().recognize(scene, std::nullopt, &view);
  const Scored s = score(found, state, db, recognizer());
  EXPECT_EQ(s.right, 1) << fmt::format("{}", fmt::join(s.lines, "\n"));
  ASSERT_EQ(found.size(), 1u);
  EXPECT_LE(found[0].score.see_through, recognizer().params().max_see_through);

  recog::RecognizerParams every_sample;
  every_sample.see_through_incidence_max_rad = 90.0 * kDeg;
  const recog::Recognizer strict(polyhedral(), every_sample);
  const auto strict_found = strict.recognize(scene, std::nullopt, &view);
  EXPECT_TRUE(strict_found.empty()) << "with every facing sample looked up, the dropped wall is seen through";
}

// Evidence over views: a kept hypothesis counts a view only when that view measured its surface. The
// same scene from a camera turned away still verifies it (the world keeps its faces) but does not
// confirm it; the tracker deletes by a hypothesis only once two views saw it (confirm_views).
TEST(RecogTrack, AViewCountsOnlyWhenItMeasuredTheObject) {
  const auto& db = polyhedral();
  const auto views = sim::viewsAround(3);
  sim::SceneState state;
  state.objects = {{"a", "box_flat", {-0.12, 0.1, 0.4}, 0}};
  const auto v = sim::captureView(state, db, simSensor(), views[0], 1);
  const scene::Projection seen = projectedFrom(v.reconstruction.brep, v.T_world_cam);
  const recog::ViewEvidence toward = evidenceOf(seen, v.T_world_cam);
  // Turned half round about its own vertical axis: the camera looks away from the table.
  const Eigen::Isometry3d T_away = v.T_world_cam * Eigen::AngleAxisd(3.14159265358979, Eigen::Vector3d::UnitY());
  const scene::Projection none = projectedFrom(v.reconstruction.brep, T_away);
  const recog::ViewEvidence away = evidenceOf(none, T_away);

  std::uint32_t next = 1;
  const auto first = recognizer().follow({}, next, v.reconstruction.brep, std::nullopt, &toward);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first[0].views, 1);
  const auto hidden = recognizer().follow(first, next, v.reconstruction.brep, std::nullopt, &away);
  ASSERT_EQ(hidden.size(), 1u) << "a view that does not see it keeps it";
  EXPECT_EQ(hidden[0].hypothesis.id, first[0].hypothesis.id);
  EXPECT_EQ(hidden[0].views, 1) << "but does not confirm it";
  const auto again = recognizer().follow(hidden, next, v.reconstruction.brep, std::nullopt, &toward);
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0].views, 2);
  EXPECT_GE(again[0].views, recognizer().params().confirm_views);
}

// box_flat's half extents and height, and the border a reconstructed face loses (boundary_inset_m).
constexpr double kFlatHx = 0.08, kFlatHy = 0.05, kFlatH = 0.04, kInset = 0.003;

// A flat box (box_flat, yawed 0.4 rad) as the reconstruction leaves it, with the given top outline
// (object frame, at z = h): every wall border 3 mm inside, the two walls the camera sees, the table.
// Returns the recognised pose's error.
// The flat box's pose in the scenes below: yawed 0.4 rad, at (0.02, 0.10) on the table.
Eigen::Isometry3d flatBoxPose() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.02, 0.10, 0.0);
  return T;
}

// The error of the one hypothesis found, which must be box_flat, against flatBoxPose().
recog::PoseError flatBoxError(const std::vector<recog::Recognition>& found) {
  if (found.size() != 1 || found[0].hypothesis.model != "box_flat") {
    ADD_FAILURE() << "box_flat not recognised alone (" << found.size() << " hypotheses)";
    return {1.0, 1.0};
  }
  return recog::poseError(found[0].hypothesis.T_world_model, flatBoxPose(), recognizer().symmetries("box_flat"),
                          recognizer().referencePoint("box_flat"));
}

recog::PoseError flatBoxFromItsTop(const std::vector<Eigen::Vector2d>& top) {
  const double hx = kFlatHx, hy = kFlatHy, h = kFlatH, in = kInset, a = hx - in, b = hy - in;
  const Eigen::Isometry3d T = flatBoxPose();
  const auto at = [&](double x, double y, double z) { return Eigen::Vector3d(T * Eigen::Vector3d(x, y, z)); };
  std::vector<brep::FaceInput> inputs(3);
  for (const auto& q : top) inputs[0].outer.push_back(at(q.x(), q.y(), h));
  inputs[1].outer = {at(-a, -hy, in), at(a, -hy, in), at(a, -hy, h - in), at(-a, -hy, h - in)};
  inputs[2].outer = {at(-hx, b, in), at(-hx, -b, in), at(-hx, -b, h - in), at(-hx, b, h - in)};
  inputs.push_back(workingSurface());
  return flatBoxError(recognizer().recognize(brep::BRep::build(inputs)));
}

// A tall box with only its top and the upper part of its front in the scene (a board in front hides
// the rest): 23 % of its surface, below min_coverage (0.27). The view `toward` measured that surface
// where the box would stand and saw through it nowhere; `away` looks away from the table; `through`
// is toward's view once the box is gone (the board and the table measured where it stood).
struct HalfHiddenBox {
  sim::SceneState state;
  brep::BRep scene;
  scene::Projection seen, none, gone;
  Eigen::Isometry3d T_toward, T_away;
  recog::ViewEvidence toward() const { return evidenceOf(seen, T_toward); }
  recog::ViewEvidence away() const { return evidenceOf(none, T_away); }
  recog::ViewEvidence through() const { return evidenceOf(gone, T_toward); }
};

const HalfHiddenBox& halfHiddenBox() {
  static const HalfHiddenBox box = [] {
    HalfHiddenBox b;
    b.state.objects = {{"a", "box_tall", {0.0, 0.0, 0.0}, 0}};              // 60 x 60 x 160 mm, x and y within ±30 mm
    auto wall = [](double y, double x0, double x1, double z0, double z1) {  // facing -y
      brep::FaceInput f;
      f.outer = {{x0, y, z0}, {x1, y, z0}, {x1, y, z1}, {x0, y, z1}};
      return f;
    };
    brep::FaceInput top;
    const brep::FaceInput table = workingSurface();
    top.outer = {{-0.029, -0.029, 0.16}, {0.029, -0.029, 0.16}, {0.029, 0.029, 0.16}, {-0.029, 0.029, 0.16}};
    // Borders 1 mm inside the true ones, as the reconstruction leaves them; the board at y = -70 mm.
    const brep::FaceInput board = wall(-0.07, -0.06, 0.06, 0.0, 0.09);
    b.scene = brep::BRep::build({top, wall(-0.03, -0.029, 0.029, 0.06, 0.159), board, table});
    b.T_toward = sensor::lookAt({0.0, -0.6, 0.45}, {0.0, 0.0, 0.08});
    b.T_away = b.T_toward * Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitY());
    b.seen = projectedFrom(b.scene, b.T_toward);
    b.none = projectedFrom(b.scene, b.T_away);
    b.gone = projectedFrom(brep::BRep::build({board, table}), b.T_toward);
    return b;
  }();
  return box;
}

// The view confirms the half-hidden box, and 17 % suffices (min_coverage_seen). Without the view,
// or from a view that does not see the box, the same scene names nothing.
TEST(RecogSeen, AnObjectTheViewConfirmsNeedsLessCoverage) {
  const auto& db = polyhedral();
  const HalfHiddenBox& b = halfHiddenBox();
  const recog::ViewEvidence toward = b.toward(), away = b.away();
  const auto found = recognizer().recognize(b.scene, std::nullopt, &toward);
  const Scored s = score(found, b.state, db, recognizer());
  EXPECT_EQ(s.right, 1) << fmt::format("{}", fmt::join(s.lines, "\n"));
  ASSERT_EQ(found.size(), 1u);
  EXPECT_GT(found[0].score.coverage, recognizer().params().min_coverage_seen + 0.02);
  EXPECT_LT(found[0].score.coverage, recognizer().params().min_coverage - 0.02) << "setup: the scene is too complete";
  EXPECT_GE(found[0].score.seen_samples, recog::kSeenSamples);
  EXPECT_LE(found[0].score.see_through, recognizer().params().max_see_through);

  EXPECT_TRUE(recognizer().recognize(b.scene).empty()) << "without the view, 23 % is too little";
  EXPECT_TRUE(recognizer().recognize(b.scene, std::nullopt, &away).empty()) << "a view that does not see it";
  recog::RecognizerParams unseen;
  unseen.min_coverage_seen = unseen.min_coverage;
  EXPECT_TRUE(recog::Recognizer(polyhedral(), unseen).recognize(b.scene, std::nullopt, &toward).empty())
      << "the lower coverage is what accepts it";
}

// Evidence over views: a view accepted the half-hidden box at min_coverage_seen. A later view that
// does not see it keeps it (the world keeps the hidden faces, and what explains them); a view that
// sees through it drops it.
TEST(RecogTrack, AnAcceptedHypothesisStaysUnseenAndGoesWhenSeenThrough) {
  const HalfHiddenBox& b = halfHiddenBox();
  const recog::ViewEvidence toward = b.toward(), away = b.away(), through = b.through();
  std::uint32_t next = 1;
  const auto first = recognizer().follow({}, next, b.scene, std::nullopt, &toward);
  ASSERT_EQ(first.size(), 1u);
  const auto unseen = recognizer().follow(first, next, b.scene, std::nullopt, &away);
  ASSERT_EQ(unseen.size(), 1u) << "a view that does not see it keeps it";
  EXPECT_EQ(unseen[0].hypothesis.id, first[0].hypothesis.id);
  EXPECT_EQ(unseen[0].views, 1) << "but does not confirm it";
  EXPECT_LT(unseen[0].score.coverage, recognizer().params().min_coverage) << "setup: the scene is too complete";
  EXPECT_TRUE(recognizer().follow(first, next, b.scene, std::nullopt, &through).empty())
      << "a view that sees through it drops it";
}

// Refinement pulls each model edge to lie boundary_inset_m outside the scene border near it, but not
// every scene border is the object's edge, and near a corner the nearest edge is a guess. Pulled as
// hard as the rest, both turn the pose: the pull of a border point falls with its depth inside the
// model face and towards a sharp model corner. Measured before that: 0.46° and 0.13°.
TEST(RecogRefine, OcclusionBordersAndRoundedCornersDoNotTurnThePose) {
  const double a = kFlatHx - kInset, b = kFlatHy - kInset;
  // Corners cut 10 mm along the edge before them and 2 mm along the one after; half of the +y edge
  // 10 mm inside (an occluder in front of it).
  const double c1 = 0.010, c2 = 0.002, occluded = b - 0.007;
  const recog::PoseError occlusion = flatBoxFromItsTop({{-a + c2, -b},
                                                        {a - c1, -b},
                                                        {a, -b + c2},
                                                        {a, b - c1},
                                                        {a - c2, b},
                                                        {0.0, b},
                                                        {0.0, occluded},
                                                        {-a + c1, occluded},
                                                        {-a, occluded - c2},
                                                        {-a, -b + c1}});
  EXPECT_LE(occlusion.rotation_rad, 0.25 * kDeg) << occlusion.rotation_rad / kDeg << " deg";
  EXPECT_LE(occlusion.translation_m, 0.0004) << 1e3 * occlusion.translation_m << " mm";
  // Each corner cut 10 mm back, with a 5 mm spike past it along the edge before it (mixed pixels).
  const double c = 0.010, o = 0.005;
  const recog::PoseError corners = flatBoxFromItsTop(
      {{-a, -b + c}, {-a + c, -b}, {a + o, -b}, {a, -b + c}, {a, b - c}, {a - c, b}, {-a - o, b}, {-a, b - c}});
  EXPECT_LE(corners.rotation_rad, 0.1 * kDeg) << corners.rotation_rad / kDeg << " deg";
}

// The flat box from +y, 45° above the table, with a board 3 cm in front of its +y edge (10 cm wide,
// 7.6 cm tall) that hides the last 5 mm of its top and most of its +y wall: the reconstructed top's
// border runs 5 mm inside the edge along 10 cm of it. The view's measured depth (φ of the true
// scene) shows the board in front of the top's plane just beyond that border, and the table far
// behind the others; `with_depth` gives the recogniser that depth. Returns the pose error.
recog::PoseError flatBoxBehindABoard(bool with_depth) {
  const double hx = kFlatHx, hy = kFlatHy, h = kFlatH, in = kInset, a = hx - in, b = hy - in;
  const Eigen::Isometry3d T = flatBoxPose();
  const auto at = [&](double x, double y, double z) { return Eigen::Vector3d(T * Eigen::Vector3d(x, y, z)); };
  const Eigen::Isometry3d T_board = T * Eigen::Translation3d(0.03, hy + 0.03, 0.0);
  const brep::FaceInput table = workingSurface();
  // The reconstruction: the top cut back where the board hides it, the +y wall left of the board,
  // the board's front, the table.
  const double hidden_x = -0.024, hidden_y = b - 0.005;
  std::vector<brep::FaceInput> inputs(3);
  for (const auto& q :
       std::vector<Eigen::Vector2d>{{-a, -b}, {a, -b}, {a, hidden_y}, {hidden_x, hidden_y}, {hidden_x, b}, {-a, b}})
    inputs[0].outer.push_back(at(q.x(), q.y(), h));
  inputs[1].outer = {at(hidden_x, hy, in), at(-a, hy, in), at(-a, hy, h - in), at(hidden_x, hy, h - in)};
  const auto board_at = [&](double x, double z) { return Eigen::Vector3d(T_board * Eigen::Vector3d(x, 0.002, z)); };
  inputs[2].outer = {board_at(0.05 - in, in), board_at(-0.05 + in, in), board_at(-0.05 + in, 0.076 - in),
                     board_at(0.05 - in, 0.076 - in)};
  inputs.push_back(table);
  const brep::BRep scene = brep::BRep::build(inputs);
  // The truth the camera measured.
  std::vector<brep::FaceInput> truth = brep::shapes::box({2 * hx, 2 * hy, h}, T, false);
  for (auto& f : brep::shapes::box({0.10, 0.004, 0.076}, T_board, false)) truth.push_back(std::move(f));
  truth.push_back(table);
  const Eigen::Isometry3d T_world_cam = sensor::lookAt(at(0.0, hy + 0.40, h + 0.40), at(0.0, 0.0, 0.5 * h));
  const scene::Projection phi = projectedFrom(brep::BRep::build(truth), T_world_cam);
  std::vector<float> depth(phi.depth_m.size(), std::nanf(""));
  for (std::size_t k = 0; k < depth.size(); ++k) {
    if (phi.face_id[k] != brep::kNoFace) depth[k] = phi.depth_m[k];
  }
  const recog::ViewEvidence view{nullptr, simSensor().config().sensor.camera.left, T_world_cam, depth};
  return flatBoxError(recognizer().recognize(scene, std::nullopt, with_depth ? &view : nullptr));
}

// Where the view's depth is at hand, a border point where the view lost the face (something in front
// of its plane just beyond it) pulls no model edge. Without the depth, the cut border's points pull
// less the deeper inside they lie (the test above), and 5 mm inside that still turns the pose by
// 1.06° and shifts it by 1.25 mm (the message gives both).
TEST(RecogRefine, ABorderTheViewLostToAnOccluderPullsNoModelEdge) {
  const recog::PoseError with = flatBoxBehindABoard(true), without = flatBoxBehindABoard(false);
  const std::string measured =
      fmt::format("with the depth {:.3f} deg {:.2f} mm, without {:.3f} deg {:.2f} mm", with.rotation_rad / kDeg,
                  1e3 * with.translation_m, without.rotation_rad / kDeg, 1e3 * without.translation_m);
  EXPECT_LE(with.rotation_rad, 0.05 * kDeg) << measured;
  EXPECT_LE(with.translation_m, 0.0003) << measured;
}

// bench_recog's clutter8 (seed 1, first view): the 12-sided ring among seven objects, its walls
// hidden and a neighbour in front of a fifth of its rim. Only its top is in the view's B-Rep, so only
// that face's borders fix its turn, and the refinement's steps shrink to about 0.8 of the last each
// time. Measured: 0.61°; 1.45° where the chosen hypotheses are not refined on until they settle
// (Search::polish), 0.97° where the borders the view lost pull as the rest (SceneFace::cut), 1.44°
// before both.
TEST(RecogRefine, ARingThatOnlyItsTopFixesInClutterIsWithinADegree) {
  const auto& db = polyhedral();
  sim::SceneState state;
  state.objects = sim::randomObjects(db, 8, 1);
  const auto v = sim::captureView(state, db, simSensor(), sim::viewsAround(2, -0.5 * std::numbers::pi + 0.4)[0], 10);
  std::vector<float> depth;
  for (const auto& p : v.capture.cloud.points) depth.push_back(p.allFinite() ? p.z() : std::nanf(""));
  const recog::ViewEvidence view{nullptr, *v.capture.cloud.intrinsics, v.T_world_cam, depth};
  const auto found = recognizer().recognize(v.reconstruction.brep, brep::Plane{Eigen::Vector3d::UnitZ(), 0.0}, &view);
  const auto ring = std::find_if(state.objects.begin(), state.objects.end(),
                                 [](const sim::SceneObject& o) { return o.model == "ring_12"; });
  ASSERT_NE(ring, state.objects.end());
  const auto hyp = std::find_if(found.begin(), found.end(),
                                [](const recog::Recognition& r) { return r.hypothesis.model == "ring_12"; });
  ASSERT_NE(hyp, found.end()) << "the ring is not recognised";
  const recog::PoseError e =
      recog::poseError(hyp->hypothesis.T_world_model, sim::place(*ring, db).T_world_object,
                       recognizer().symmetries("ring_12"), recognizer().referencePoint("ring_12"));
  EXPECT_LE(e.rotation_rad, 1.0 * kDeg) << e.rotation_rad / kDeg << " deg";
  EXPECT_LE(e.translation_m, 0.002) << 1e3 * e.translation_m << " mm";
}

// A world face can grow over its object's edge: merged views, or a neighbour's top at the same
// height. Here the top runs on 18-22 mm past the edge over the front wall, along 70 mm of it. A
// border pull as strong there as 3 mm outside drew eval_5's 16-sided prism off its seven measured
// walls (`facet explore` of eval_5, seed 2, at a111c99: a wrong hypothesis), and this box past both
// bounds below; once the pose has settled, a point outside by more than twice boundary_inset_m pulls
// with the square of that over its distance.
TEST(RecogRefine, ATopGrownOverItsEdgeDoesNotDrawThePoseOff) {
  const double a = kFlatHx - kInset, b = kFlatHy - kInset;
  const recog::PoseError e = flatBoxFromItsTop(
      {{-a, -b}, {-0.03, -b}, {-0.02, -b - 0.018}, {0.03, -b - 0.022}, {0.04, -b}, {a, -b}, {a, b}, {-a, b}});
  EXPECT_LE(e.rotation_rad, 0.3 * kDeg) << e.rotation_rad / kDeg << " deg";
  EXPECT_LE(e.translation_m, 0.0015) << 1e3 * e.translation_m << " mm";
}

// Selection over views: a wrong model that fits part of an object (two steps, stairs_2, on the side
// of a U-block, as the recogniser once took them from one view in `eval_4`) is kept below
// compete_coverage, and so competes with the new candidates of each later view: from the front, the
// U-block explains the same faces with more of its surface and takes them over. Where the kept
// hypothesis claims its faces (compete_coverage 0), it stays.
TEST(RecogTrack, AWrongModelOnPartOfAnObjectYieldsToTheRightOne) {
  const auto& db = polyhedral();
  sim::SceneState state;
  state.objects = {{"a", "u_block", {-0.2758, 0.2258, 21.746 * kDeg}, 0}};
  recog::Recognition wrong;
  wrong.hypothesis.id = 7;
  wrong.hypothesis.model = "stairs_2";
  wrong.hypothesis.T_world_model =
      Eigen::Translation3d(-0.26183, 0.23134, 0.0) * Eigen::AngleAxisd(0.37714, Eigen::Vector3d::UnitZ());
  const auto v = sim::captureView(state, db, simSensor(), sensor::lookAt({0.0, -0.3, 0.45}, {0.0, 0.15, 0.0}), 1);
  const scene::Projection current = projectedFrom(v.reconstruction.brep, v.T_world_cam);
  const recog::ViewEvidence view = evidenceOf(current, v.T_world_cam);

  std::uint32_t next = 8;
  const auto out = recognizer().follow({wrong}, next, v.reconstruction.brep, std::nullopt, &view);
  const Scored s = score(out, state, db, recognizer());
  ASSERT_EQ(out.size(), 1u) << fmt::format("{}", fmt::join(s.lines, "\n"));
  EXPECT_EQ(out[0].hypothesis.model, "u_block");
  EXPECT_EQ(s.right, 1) << fmt::format("{}", fmt::join(s.lines, "\n"));
  EXPECT_EQ(out[0].hypothesis.id, 8u) << "a new hypothesis, not the wrong one renamed";

  recog::RecognizerParams claims;
  claims.compete_coverage = 0.0;
  next = 8;
  const auto kept =
      recog::Recognizer(polyhedral(), claims).follow({wrong}, next, v.reconstruction.brep, std::nullopt, &view);
  ASSERT_EQ(kept.size(), 1u) << "setup: the wrong model verifies on the U-block's faces";
  EXPECT_EQ(kept[0].hypothesis.model, "stairs_2");
  EXPECT_EQ(kept[0].hypothesis.id, 7u);
}
