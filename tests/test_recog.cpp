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
  std::vector<std::string> lines;
};

// Each hypothesis against the placements: right when the model matches one within 5 mm and 3°.
Scored score(const std::vector<recog::Recognition>& found, const sim::SceneState& state,
             const brep::ObjectDatabase& db, const recog::Recognizer& rec) {
  Scored s;
  for (const auto& r : found) {
    bool right = false;
    for (const auto& o : state.objects) {
      if (o.model != r.hypothesis.model) continue;
      const auto e = recog::poseError(r.hypothesis.T_world_model, sim::place(o, db).T_world_object,
                                      rec.symmetries(o.model), rec.referencePoint(o.model));
      right = right || (e.translation_m <= 0.005 && e.rotation_rad <= 3 * kDeg);
      s.lines.push_back(fmt::format("{} vs {}: {:.1f} mm {:.2f} deg, coverage {:.2f}", r.hypothesis.model, o.id,
                                    1e3 * e.translation_m, e.rotation_rad / kDeg, r.score.coverage));
    }
    if (!right) s.lines.push_back(fmt::format("wrong: {} coverage {:.2f} faces {}", r.hypothesis.model, r.score.coverage,
                                              r.score.explained_model_faces));
    (right ? s.right : s.wrong) += 1;
  }
  return s;
}

}  // namespace

TEST(RecogSymmetry, GroupsOfTheDatabaseModels) {
  const auto& db = polyhedral();
  auto order = [&](const char* name) { return recog::symmetryGroup(db.at(name).brep).size(); };
  EXPECT_EQ(order("cube_60"), 24u);
  EXPECT_EQ(order("box_flat"), 4u);
  EXPECT_EQ(order("hex_prism"), 12u);
  EXPECT_EQ(order("l_block"), 2u);  // the L's mirror plane and its extrusion: a 180° turn
  EXPECT_EQ(order("wedge"), 1u);
  for (const auto& m : db) {
    for (const auto& S : recog::symmetryGroup(m.brep)) {
      EXPECT_NEAR(S.linear().determinant(), 1.0, 1e-9) << m.name;
    }
  }
}

TEST(RecogAlone, EachModelAtRandomPosesIsRecognisedOnce) {
  const auto& db = polyhedral();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> yaw(-3.14159, 3.14159), xy(-0.08, 0.08);
  const auto views = sim::viewsAround(3);
  int right = 0, total = 0;
  double ms = 0;
  for (std::size_t k = 0; k < db.size(); ++k) {
    for (int trial = 0; trial < 2; ++trial) {
      sim::SceneState state;
      state.objects.push_back({"o", db[k].name, {xy(rng), 0.08 + xy(rng), yaw(rng)}, 0});
      const auto v = sim::captureView(state, db, simSensor(), views[static_cast<std::size_t>(trial)], 100 * k + trial);
      const auto t0 = std::chrono::steady_clock::now();
      const auto found = recognizer().recognize(v.reconstruction.brep);
      ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      const Scored s = score(found, state, db, recognizer());
      ++total;
      right += s.right == 1 && s.wrong == 0 ? 1 : 0;
      EXPECT_EQ(s.wrong, 0) << db[k].name << " trial " << trial << ":\n" << fmt::format("{}", fmt::join(s.lines, "\n"));
      if (s.right != 1) fmt::print("missed {} trial {} ({} hypotheses) {}\n", db[k].name, trial, found.size(), fmt::join(s.lines, "; "));
    }
  }
  fmt::print("alone: {} of {} right, {:.1f} ms per view\n", right, total, ms / total);
  EXPECT_GE(right, static_cast<int>(0.9 * total));
}
