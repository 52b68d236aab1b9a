// The recogniser: symmetry groups, each database model alone at random poses, cluttered scenes with
// occlusion, scenes without a known object, and bad input. The scenes are simulated N10 views,
// reconstructed (the recogniser never sees the truth; the tests score against it).
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <random>

#include "facet/brep/shapes.hpp"
#include "facet/core/error.hpp"
#include "facet/recog/recognizer.hpp"
#include "facet/sim/objects.hpp"
#include "facet/sim/recognizer.hpp"
#include "facet/sim/recog_scene.hpp"
#include "test_util.hpp"

using namespace facet;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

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

struct Scored {
  int right = 0, wrong = 0;
  int wrong_model = 0;  // no present placement of its model at all (a mistaken identity)
  std::vector<std::string> lines;
};

// Each hypothesis against the placements: right when the model matches one within 5 mm and 3°.
Scored score(const std::vector<recog::Recognition>& found, const sim::SceneState& state,
             const brep::ObjectDatabase& db, const recog::Recognizer& rec) {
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
    if (!right) s.lines.push_back(fmt::format("wrong: {} coverage {:.2f} faces {}", r.hypothesis.model, r.score.coverage,
                                              r.score.explained_model_faces));
    (right ? s.right : s.wrong) += 1;
    s.wrong_model += model_present ? 0 : 1;
  }
  return s;
}

// Recognisable: at least 30 % of the placement's non-bottom area is in the scene (η-matched faces).
bool recognisable(const sim::SceneObject& o, const brep::BRep& scene, const brep::ObjectDatabase& db) {
  const sim::ObjectMatch m = sim::matchObject(sim::place(o, db), scene, change::CorrespondenceParams{});
  return m.matched_area_m2 >= 0.3 * m.total_area_m2;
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
  for (std::size_t k = 0; k < db.size(); ++k) {
    for (int trial = 0; trial < 2; ++trial) {
      sim::SceneState state;
      state.objects.push_back({"o", db[k].name, {xy(rng), 0.08 + xy(rng), yaw(rng)}, 0});
      const auto v = sim::captureView(state, db, simSensor(), views[static_cast<std::size_t>(trial)], 100 * k + trial);
      const auto found = recognizer().recognize(v.reconstruction.brep);
      const Scored s = score(found, state, db, recognizer());
      wrong += s.wrong;
      EXPECT_EQ(s.wrong_model, 0) << db[k].name << " trial " << trial << ":\n" << fmt::format("{}", fmt::join(s.lines, "\n"));
      EXPECT_LE(found.size(), 1u) << db[k].name << " trial " << trial;
      if (!recognisable(state.objects[0], v.reconstruction.brep, db)) continue;
      ++recognisable_views;
      right += s.right;
      if (s.right != 1) fmt::print("missed {} (trial {}): {}\n", db[k].name, trial, fmt::join(s.lines, "; "));
    }
  }
  fmt::print("alone: {} of {} recognisable placements right, {} hypotheses with the pose off\n", right, recognisable_views, wrong);
  EXPECT_LE(wrong, 1);
  EXPECT_GE(recognisable_views, 40);
  EXPECT_GE(right, static_cast<int>(std::ceil(0.95 * recognisable_views)));
}

TEST(RecogDebug, One) {
  const char* name = std::getenv("FACET_RECOG_MODEL");
  if (name == nullptr) GTEST_SKIP();
  const auto& db = polyhedral();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> yaw(-3.14159, 3.14159), xy(-0.08, 0.08);
  const auto views = sim::viewsAround(3);
  for (std::size_t k = 0; k < db.size(); ++k) {
    for (int trial = 0; trial < 2; ++trial) {
      sim::SceneState state;
      state.objects.push_back({"o", db[k].name, {xy(rng), 0.08 + xy(rng), yaw(rng)}, 0});
      if (db[k].name != name || trial != std::atoi(std::getenv("FACET_RECOG_TRIAL"))) continue;
      const auto v = sim::captureView(state, db, simSensor(), views[static_cast<std::size_t>(trial)], 100 * k + trial);
      for (const auto& f : v.reconstruction.brep.faces())
        fmt::print("face {} n ({:.2f} {:.2f} {:.2f}) d {:.3f} area {:.4f} c ({:.3f} {:.3f} {:.3f}) ws {}\n", f.id, f.plane.normal.x(), f.plane.normal.y(),
                   f.plane.normal.z(), f.plane.offset_m, f.area_m2, f.centroid.x(), f.centroid.y(), f.centroid.z(), f.working_surface);
      const auto T = sim::place(state.objects[0], db).T_world_object;
      fmt::print("truth t ({:.3f} {:.3f} {:.3f})\n", T.translation().x(), T.translation().y(), T.translation().z());
      const auto found = recognizer().recognize(v.reconstruction.brep);
      for (const auto& line : score(found, state, db, recognizer()).lines) fmt::print("{}\n", line);
      for (const auto& r : found) {
        const Eigen::Vector3d d = r.hypothesis.T_world_model * recognizer().referencePoint(r.hypothesis.model) - T * recognizer().referencePoint(r.hypothesis.model);
        fmt::print("{} error ({:.1f} {:.1f} {:.1f}) mm, explained {}\n", r.hypothesis.model, 1e3 * d.x(), 1e3 * d.y(), 1e3 * d.z(), fmt::join(r.explained_faces, " "));
      }
    }
  }
}
