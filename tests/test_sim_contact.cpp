// Contact in the simulation: round arms that rest on the table and hold things, objects
// that touch and stack, and the deletion rule that must not take a present neighbour with a removed
// object, run through the whole pipeline.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>

#include "facet/core/error.hpp"
#include "facet/sim/run.hpp"
#include "test_util.hpp"

namespace facet::sim {
namespace {

const std::filesystem::path kSource = FACET_SOURCE_DIR;

RunParams oracleParams() {
  RunParams p = loadRunParams(kSource / "calib");
  p.recognizer = RecognizerKind::kOracle;
  return p;
}

// No hypotheses at all: the oracle misses every object, so the paper's policy deletes by neighbour
// closure alone.
RunParams noHypothesisParams() {
  RunParams p = oracleParams();
  p.oracle.miss_rate = 1.0;
  return p;
}

Scenario scenario(const std::string& name) { return loadScenario(kSource / "data" / "scenarios" / (name + ".json")); }

// World faces of `object` by the bookkeeping.
std::size_t facesOf(const ScenarioResult& r, const std::string& object) {
  std::size_t n = 0;
  for (const auto& [id, o] : r.world_origins)
    n += (o.kind == FaceOwner::Kind::kObject && o.object == object && r.world.findFace(id) != brep::kInvalid) ? 1 : 0;
  return n;
}

// --- The round arm ------------------------------------------------------------------------------

ArmParams roundArm(bool resting, const std::string& holding = "") {
  ArmParams p;
  p.entry_xy = {0.62, -0.08};
  p.reach_xy = {0.22, -0.02};
  p.height_m = 0.12;
  p.shape = ArmShape::kRound;
  p.resting = resting;
  p.holding = holding;
  return p;
}

TEST(SimRoundArm, ClosedOutwardFacingGeometryRestingOnTheTableAndAHeldObjectThatMovesWithIt) {
  const auto db = loadDatabase(kSource / "data");
  // Floating: hand (12 sides + 2) and forearm (14 sides + 2 caps), each a closed solid, faces outwards.
  const Arm floating = makeArm(roundArm(false), db);
  ASSERT_EQ(floating.faces.size(), 14u + 16u);
  brep::BuildParams bp;
  bp.snap_tol_m = 1e-6;
  const brep::BRep b = brep::BRep::build(floating.faces, bp);
  EXPECT_TRUE(b.validate().empty());
  for (const auto& h : b.halfedges()) EXPECT_NE(h.twin, brep::kInvalid) << "a floating arm is closed";
  for (const auto& [first, count] : {std::pair<std::size_t, std::size_t>{0, 14}, {14, 16}}) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    std::size_t n = 0;
    for (std::size_t i = first; i < first + count; ++i) {
      for (const auto& p : floating.faces[i].outer) c += p, ++n;
    }
    c /= static_cast<double>(n);
    for (std::size_t i = first; i < first + count; ++i) {
      const brep::Face& f = b.faces()[i];
      EXPECT_GT(f.plane.normal.dot(f.centroid - c), 0.0) << "face " << i << " faces inwards";
    }
  }
  double z_min = 1.0, hand_min = 1.0;
  for (std::size_t i = 0; i < floating.faces.size(); ++i) {
    for (const auto& p : floating.faces[i].outer)
      (i < 14 ? hand_min : z_min) = std::min(i < 14 ? hand_min : z_min, p.z());
  }
  EXPECT_NEAR(hand_min, 0.12, 1e-9) << "the hand floats at height_m";
  EXPECT_GT(z_min, 0.09) << "the forearm's wrist (Ø 60 mm) hangs a little below the 30 mm hand, in the air";

  // Resting: the bottom facet of the forearm and the hand's bottom lie in z = 0 (and are left out).
  const Arm resting = makeArm(roundArm(true, "cube_60"), db);
  std::size_t on_table = 0;
  z_min = 1.0;
  for (const auto& f : resting.faces) {
    for (const auto& p : f.outer) {
      z_min = std::min(z_min, p.z());
      on_table += std::abs(p.z()) < 1e-9 ? 1 : 0;
    }
  }
  EXPECT_NEAR(z_min, 0.0, 1e-9);
  EXPECT_GE(on_table, 8u) << "forearm, hand and cube touch the table along their bottoms";
  EXPECT_EQ(resting.held_faces, 5u) << "the cube without its bottom";
  EXPECT_EQ(resting.footprint.size(), 3u);

  // The held cube is the arm's, stands beyond the fingertips and moves with the hand.
  SceneState state;
  state.arm = resting;
  const TruthScene truth = buildTruth(state, db);
  std::size_t arm_faces = 0, held = 0;
  for (const auto& [id, o] : truth.owner) {
    arm_faces += o.kind == FaceOwner::Kind::kArm ? 1 : 0;
    held += o.kind == FaceOwner::Kind::kArm && o.model_face != brep::kNoFace ? 1 : 0;
  }
  EXPECT_EQ(arm_faces, resting.faces.size());
  EXPECT_EQ(held, 5u);
  ArmParams further = roundArm(true, "cube_60");
  further.reach_xy += Eigen::Vector2d(-0.05, 0.0);
  const Arm moved = makeArm(further, db);
  EXPECT_LT(
      (moved.T_world_held.translation() - resting.T_world_held.translation() - Eigen::Vector3d(-0.05, 0, 0)).norm(),
      0.01);
  EXPECT_GT((resting.T_world_held.translation().head<2>() - Eigen::Vector2d(0.22, -0.02)).norm(), 0.03);

  // A resting arm cannot lie on an object; a missing model is named.
  state.objects = {{"a", "box_flat", {0.40, -0.07, 0.0}, 0, ""}};
  EXPECT_NE(facet::testing::errorOf([&] { (void)buildTruth(state, db); }).find("the resting arm lies on object 'a'"),
            std::string::npos);
  EXPECT_NE(facet::testing::errorOf([&] { (void)makeArm(roundArm(true, "teapot"), db); }).find("holding 'teapot'"),
            std::string::npos);
}

TEST(SimRoundArm, ScenarioKeepsTheWorldValidAfterEveryViewAndTheArmLeavesWithWhatItHeld) {
  const Scenario s = scenario("round_arm");
  Runner runner(oracleParams(), loadDatabase(kSource / "data"));
  for (std::size_t n = 1; n <= s.views.size(); ++n) {  // the world after every view
    Scenario upto = s;
    upto.views.resize(n);
    const ScenarioResult r = runner.run(upto);
    EXPECT_TRUE(r.world.validate().empty()) << "after view " << n - 1;
    for (const auto& f : r.views.back().failures) ADD_FAILURE() << "view " << n - 1 << ": " << f;
    if (n == 1) {
      EXPECT_GE(r.views.back().tally.at("arm").after, 1u) << "the arm (and the cube) are in the world";
    }
    if (n == s.views.size()) {
      EXPECT_EQ(r.views.back().ghost_faces, 0u) << "no arm face left, the held cube's neither";
    }
  }
}

// --- Touching and stacked placements ------------------------------------------------------------

TEST(SimContactScene, GapsOfZeroToTwoMillimetresAreTouchingAndAMillimetreOfOverlapIsRefused) {
  const auto db = loadDatabase(kSource / "data");
  auto touching = [&](double gap_m) {
    Scenario s;
    s.name = "pair";
    s.objects = {{"a", "box_flat", {0.0, 0.1, 0.0}, 0, ""}, {"b", "cube_60", {0.08 + 0.03 + gap_m, 0.1, 0.0}, 0, ""}};
    return s;
  };
  for (double gap : {0.0, 0.001, 0.002}) {
    SceneState state;
    EXPECT_NO_THROW(state = initialState(touching(gap), db)) << gap;
    EXPECT_NO_THROW((void)buildTruth(state, db)) << gap;
    EXPECT_NEAR(footprintDistance(db, state.objects[0], state.objects[1]), gap, 1e-6);
  }
  const std::string error = facet::testing::errorOf([&] { (void)initialState(touching(-0.001), db); });
  EXPECT_NE(error.find("pair: objects[0] 'a' (box_flat) overlaps 'b' (cube_60) by 1.0 mm"), std::string::npos) << error;

  // touchingPose: any yaw and side, the footprints end up the asked gap apart.
  SceneState state = initialState(touching(0.05), db);
  for (double gap : {0.0, 0.001, 0.002}) {
    const TablePose p = touchingPose(state, db, "t_block", 0.4, "a", 2.0, gap);
    EXPECT_NEAR(footprintDistance(db, state.objects[0], {"t", "t_block", p, 0, ""}), gap, 2e-5);
    PlacementParams loose;
    loose.clearance_m = 0;
    EXPECT_TRUE(isFree(state, db, "t_block", p, loose)) << placementConflict(state, db, "t_block", p, loose);
  }
}

TEST(SimContactScene, AStackStandsOnTheTopFaceAndItsSupportCannotBeTakenAway) {
  const auto db = loadDatabase(kSource / "data");
  Scenario s = scenario("stacked");
  SceneState state = initialState(s, db);
  EXPECT_NEAR(state.objects[1].pose.z_m, 0.04, 1e-12) << "the cube stands on the flat box's top";
  const TruthScene truth = buildTruth(state, db);
  EXPECT_TRUE(truth.brep.validate().empty());
  EXPECT_NEAR(truth.objects[1].T_world_object.translation().z(), 0.04, 1e-12);
  // The support stays while something stands on it; the upper one can go, then the support.
  Change c;
  c.op = Change::Op::kRemove;
  c.object = "a";
  EXPECT_NE(facet::testing::errorOf([&] { applyChange(state, c, db); }).find("'a' cannot be removed: 's' stands on it"),
            std::string::npos);
  c.op = Change::Op::kMove;
  EXPECT_NE(facet::testing::errorOf([&] { applyChange(state, c, db); }).find("'a' cannot be moved"), std::string::npos);
  c.op = Change::Op::kRemove;
  c.object = "s";
  applyChange(state, c, db);
  c.object = "a";
  EXPECT_NO_THROW(applyChange(state, c, db));
  // A footprint larger than the top face, and a support without a flat top, are refused by name.
  s.objects[1].model = "box_long";
  EXPECT_NE(facet::testing::errorOf([&] {
              (void)initialState(s, db);
            }).find("'s' (box_long) on 'a' (box_flat): its footprint is not within"),
            std::string::npos);
  s.objects[0].model = "wedge";
  s.objects[1].model = "cube_60";
  EXPECT_NE(facet::testing::errorOf([&] { (void)initialState(s, db); }).find("cannot stand on 'a' (wedge)"),
            std::string::npos);
}

TEST(SimContactScene, NewFieldsRoundTripAndBadOnesAreNamed) {
  for (const char* name : {"touching", "stacked", "round_arm"}) {
    const Scenario s = scenario(name);
    EXPECT_EQ(toJson(parseScenario(toJson(s), "mem")), toJson(s)) << name;
  }
  const Scenario arm = scenario("round_arm");
  const Change& c = arm.views[0].changes[0];
  EXPECT_EQ(c.arm_shape, ArmShape::kRound);
  EXPECT_TRUE(c.arm_resting);
  EXPECT_EQ(c.arm_holding, "cube_60");
  EXPECT_EQ(scenario("stacked").objects[1].on, "a");
  auto error = [](const std::string& change) {
    return facet::testing::errorOf([&] {
      parseScenario(R"({"name": "x", "objects": [], "views": [{"eye": [0,0,1], "target": [0,0,0], "changes": [)" +
                        change + "]}]}",
                    "my.json");
    });
  };
  EXPECT_NE(error(R"({"op": "arm", "entry_xy": [0.6, 0], "reach_xy": [0.1, 0], "arm_shape": "square"})")
                .find("my.json: views[0]: changes[0]: arm_shape 'square' is not one of boxes, round"),
            std::string::npos);
  EXPECT_NE(error(R"({"op": "arm", "entry_xy": [0.6, 0], "reach_xy": [0.1, 0], "arm_resting": 1})")
                .find("changes[0]: 'arm_resting' must be true or false"),
            std::string::npos);
  EXPECT_NE(error(R"({"op": "add", "object": "c", "model": "cube_60", "x_m": 0, "y_m": 0, "on": 3})")
                .find("changes[0]: 'on' must be a string"),
            std::string::npos);
}

// --- Deleting next to present objects, through the pipeline ---------------------------------------

// Removing one of touching objects deletes it whole and not a face of the other two (the closure's
// 5 mm gap and the snapped shared edges join them in the world), with the oracle's hypotheses and
// without any.
// Runs the scenario's first view alone, then the whole scenario, with the oracle's hypotheses and with
// none; fails on every unmet expectation and false removal of the second view, then hands the two
// results to `check`.
template <class Check>
void removalCase(const char* name, Check check) {
  const auto db = loadDatabase(kSource / "data");
  const Scenario s = scenario(name);
  Scenario first = s;
  first.views.resize(1);
  for (const RunParams& params : {oracleParams(), noHypothesisParams()}) {
    const char* kind = params.oracle.miss_rate >= 1.0 ? "no hypotheses" : "oracle";
    Runner runner(params, db);
    const ScenarioResult before = runner.run(first);
    const ScenarioResult r = runner.run(s);
    ASSERT_EQ(r.views.size(), 2u) << kind;
    const ViewResult& v = r.views[1];
    for (const auto& f : v.failures) ADD_FAILURE() << kind << ": " << f;
    for (const auto& f : v.false_removals)
      ADD_FAILURE() << kind << ": false removal of face " << f.face << " of " << f.owner << " by " << f.rule;
    EXPECT_TRUE(r.world.validate().empty()) << kind;
    check(kind, before, r);
  }
}

TEST(SimContactDeletion, RemovingOneOfTouchingObjectsKeepsEveryFaceOfItsNeighbours) {
  removalCase("touching", [](const char* kind, const ScenarioResult& before, const ScenarioResult& r) {
    EXPECT_GT(r.views[1].deleted, 0u) << kind;
    EXPECT_EQ(facesOf(r, "a"), 0u) << kind << ": the removed box goes whole";
    for (const char* kept : {"b", "c"}) {
      EXPECT_GT(facesOf(before, kept), 0u) << kind << ": '" << kept << "' was seen";
      EXPECT_GE(facesOf(r, kept), facesOf(before, kept)) << kind << ": '" << kept << "' lost a face";
    }
  });
}

TEST(SimContactDeletion, TakingTheUpperObjectOffAStackKeepsTheLowerOne) {
  removalCase("stacked", [](const char* kind, const ScenarioResult& before, const ScenarioResult& r) {
    EXPECT_EQ(facesOf(r, "s"), 0u) << kind;
    EXPECT_GT(facesOf(before, "a"), 0u) << kind;
    EXPECT_GE(facesOf(r, "a"), facesOf(before, "a")) << kind << ": the box below lost a face";
  });
}

// --- The evaluation scene generator ---------------------------------------------------------------

TEST(SimContactScene, EvaluationScenesCanHoldRoundArmsTouchingPairsAndStacks) {
  const auto db = loadDatabase(kSource / "data");
  EvaluationSceneOptions options;
  options.arm_shape = ArmShape::kRound;
  options.touching_pairs = 2;
  options.stacks = 1;
  std::size_t resting = 0, holding = 0, stacked = 0, touching = 0;
  for (int i = 0; i < 5; ++i) {
    const Scenario s = evaluationScene(i, db, static_cast<std::uint64_t>(i + 1), options);
    EXPECT_EQ(toJson(s), toJson(evaluationScene(i, db, static_cast<std::uint64_t>(i + 1), options))) << "deterministic";
    const SceneState state = initialState(s, db);
    for (const auto& o : state.objects) {
      stacked += o.on.empty() ? 0 : 1;
      for (const auto& x : state.objects) {
        if (o.id < x.id && o.on.empty() && x.on.empty() && footprintDistance(db, o, x) <= 0.002 + 1e-6) ++touching;
      }
    }
    for (const auto& c : s.views[1].changes) {
      if (c.op != Change::Op::kArm) continue;
      EXPECT_EQ(c.arm_shape, ArmShape::kRound);
      resting += c.arm_resting ? 1 : 0;
      holding += c.arm_holding.empty() ? 0 : 1;
    }
  }
  EXPECT_GE(touching, 5u);
  EXPECT_GE(stacked, 2u);
  EXPECT_GE(resting, 1u);
  EXPECT_GE(holding, 1u);
  // One of them through the pipeline: every view's update keeps the world valid, the arm leaves.
  Runner runner(oracleParams(), db);
  const ScenarioResult r = runner.run(evaluationScene(0, db, 1, options));
  EXPECT_TRUE(r.world.validate().empty());
  EXPECT_EQ(r.views.back().tally.contains("arm") ? r.views.back().tally.at("arm").after : 0u, 0u);
  std::size_t false_removals = 0;
  for (const auto& v : r.views) false_removals += v.false_removals.size();
  std::printf("eval_1 with contacts: %zu false removals, %zu ghost faces at the end\n", false_removals,
              r.views.back().ghost_faces);
  EXPECT_EQ(false_removals, 0u);
  EXPECT_EQ(r.views.back().ghost_faces, 0u) << "measured 0 with the oracle's hypotheses";
}

}  // namespace
}  // namespace facet::sim
