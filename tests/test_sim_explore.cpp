// Active vision in the simulation: Runner::explore with the view planner in the loop, the
// random baseline, the planned scenario format, and what a planned view does that a fixed sweep
// does not (a ghost arm removed, a box hidden behind a panel measured).
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <set>
#include <string>

#include "facet/core/error.hpp"
#include "facet/sim/run.hpp"
#include "test_util.hpp"

namespace facet::sim {
namespace {

const std::filesystem::path kSource = FACET_SOURCE_DIR;

// Under the sanitizers every view costs several times more: fewer candidates and views there.
#ifdef FACET_SANITIZED
constexpr int kCandidates = 32;
constexpr std::size_t kBudget = 5;
#else
constexpr int kCandidates = 64;
constexpr std::size_t kBudget = 8;
#endif

SceneObject object(const char* id, const char* model, double x, double y, double yaw_deg) {
  return {id, model, {x, y, yaw_deg * std::numbers::pi / 180.0}, 0};
}

ViewSpec lookFrom(const char* label, Eigen::Vector3d eye, Eigen::Vector3d target) {
  ViewSpec v;
  v.label = label;
  v.eye = eye;
  v.target = target;
  return v;
}

Change armChange(Eigen::Vector2d entry, Eigen::Vector2d reach, double height_m) {
  return Change{.op = Change::Op::kArm, .arm_entry_xy = entry, .arm_reach_xy = reach, .arm_height_m = height_m};
}

// One runner for the suite: the Vulkan device, the candidates (the arm's IK) and the models'
// symmetries are made once. The oracle recogniser: recognition is not what these tests are about.
class SimExplore : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    RunParams p = loadRunParams(kSource / "calib");
    p.recognizer = RecognizerKind::kOracle;
    runner_ = std::make_unique<Runner>(p, loadDatabase(kSource / "data"));
  }
  static void TearDownTestSuite() { runner_.reset(); }

  static ExploreParams params(std::size_t budget = kBudget) {
    ExploreParams e;
    e.budget = budget;
    e.candidates.count = kCandidates;
    return e;
  }

  // An arm reaching in from the right in the first view; the fixed views after it look at the left
  // half of the table only, so nothing they measure shows where the arm was.
  static Scenario armOnTheRight() {
    Scenario s;
    s.name = "arm_right_fixed_left";
    s.objects = {object("a", "l_block", -0.20, 0.05, 20), object("b", "box_flat", -0.25, 0.22, 0),
                 object("c", "cube_60", 0.05, 0.20, 0)};
    ViewSpec first = lookFrom("front", {0.0, -0.30, 0.45}, {0.0, 0.15, 0.0});
    first.changes = {armChange({0.62, -0.05}, {0.12, 0.05}, 0.14)};
    s.views = {first, lookFrom("left_low", {-0.45, -0.30, 0.42}, {-0.30, 0.12, 0.0}),
               lookFrom("left_high", {-0.30, -0.25, 0.60}, {-0.30, 0.15, 0.0})};
    return s;
  }

  // A 180 mm standing board in front of a 60 mm cube, seen from the front: the cube is hidden.
  static Scenario cubeBehindPanel() {
    Scenario s;
    s.name = "cube_behind_panel";
    s.objects = {object("p", "panel", 0.0, 0.05, 0), object("b", "cube_60", 0.0, 0.16, 0),
                 object("c", "hex_prism", -0.25, 0.05, 0)};
    s.views = {lookFrom("front", {0.0, -0.30, 0.45}, {0.0, 0.15, 0.0})};
    return s;
  }

  static std::unique_ptr<Runner> runner_;
};

std::unique_ptr<Runner> SimExplore::runner_;

std::size_t armFacesAfter(const ViewResult& v) {
  const auto it = v.tally.find("arm");
  return it == v.tally.end() ? 0 : it->second.after;
}

// One cube alone on the table, nothing changes: after a few views every face is decided and the
// object recognised, so the planner must stop well before a generous budget, saying why.
TEST_F(SimExplore, StopsWhenNothingIsLeftToDecide) {
  Scenario s;
  s.name = "one_cube";
  s.mode = ViewMode::kPlanned;
  s.objects = {object("a", "cube_60", 0.0, 0.10, 15)};
  s.views = {lookFrom("front", {0.0, -0.30, 0.45}, {0.0, 0.10, 0.0})};
  const std::size_t budget = 3 * kBudget;
  const ScenarioResult r = runner_->explore(s, params(budget));
  EXPECT_LT(r.views.size(), budget) << r.stopped;
  EXPECT_EQ(r.stopped.rfind("planner: no reachable view decides", 0), 0u) << r.stopped;
  EXPECT_EQ(r.views.back().ghost_faces, 0u);
  EXPECT_TRUE(r.world.validate().empty());
}

// The arm's faces stay in the world after a fixed sweep that never looks where the arm was (the
// premise), and a planned view looks there and removes them.
TEST_F(SimExplore, PlannedViewRemovesTheGhostArmAFixedSweepLeaves) {
  const Scenario s = armOnTheRight();
  const ScenarioResult fixed = runner_->run(s);
  ASSERT_GT(armFacesAfter(fixed.views.front()), 0u) << "premise: the first view sees the arm";
  ASSERT_GT(fixed.views.back().ghost_faces, 0u) << "premise: the fixed views leave the arm's faces in the world";

  const ScenarioResult explored = runner_->explore(s, params());
  ASSERT_GT(armFacesAfter(explored.views.front()), 0u);
  EXPECT_EQ(explored.views.back().ghost_faces, 0u) << explored.stopped;
  std::optional<std::size_t> removed_in;
  for (std::size_t k = 1; k < explored.views.size() && !removed_in; ++k) {
    if (armFacesAfter(explored.views[k - 1]) > 0 && armFacesAfter(explored.views[k]) == 0) removed_in = k;
  }
  ASSERT_TRUE(removed_in.has_value()) << "no view removed the arm's faces";
  const ViewResult& v = explored.views[*removed_in];
  ASSERT_TRUE(v.planned.has_value()) << "the view that removed the arm was not a planned one";
  EXPECT_FALSE(v.planned->random);
  EXPECT_GT(v.tally.at("arm").removed, 0u) << "the arm's faces left by R, not by chance";
  std::printf("arm removed in view %zu (%s): %s\n", *removed_in, v.label.c_str(), v.planned->plan.reason.c_str());
}

// The cube behind the panel is not in the world after the first view (the premise); one of the next
// three planned views measures it: by the bookkeeping, world faces of the cube appear. (The second
// view may go to the hex prism, whose faces wait to be recognised and weigh as much.)
TEST_F(SimExplore, PlannedViewMeasuresTheBoxBehindThePanel) {
  const Scenario s = cubeBehindPanel();
  const ScenarioResult r = runner_->explore(s, params(4));
  ASSERT_GE(r.views.size(), 2u) << r.stopped;
  const auto cubeFaces = [](const ViewResult& v) {
    const auto it = v.tally.find("b");
    return it == v.tally.end() ? std::size_t{0} : it->second.after;
  };
  ASSERT_EQ(cubeFaces(r.views[0]), 0u) << "premise: the panel hides the cube from the first view";
  bool measured = false;
  for (std::size_t k = 1; k < r.views.size(); ++k) {
    ASSERT_TRUE(r.views[k].planned.has_value());
    std::printf("view %zu (%s): cube faces %zu; %s\n", k, r.views[k].label.c_str(), cubeFaces(r.views[k]),
                r.views[k].planned->plan.reason.c_str());
    measured = measured || cubeFaces(r.views[k]) >= 2;
  }
  EXPECT_TRUE(measured) << "neither planned view measured two faces of the cube";
}

// Every chosen view is one of the candidates, reached within the joint limits, and its pose is what
// the kinematics give for its joint angles.
TEST_F(SimExplore, ChosenViewsAreReachableCandidates) {
  const Scenario s = loadScenario(kSource / "data" / "scenarios" / "explore_arm.json");
  const ExploreParams p = params();
  const ScenarioResult r = runner_->explore(s, p);
  const auto& candidates = runner_->candidates(s, p.candidates);
  const RobotSetup robot = runner_->params().robot;
  ASSERT_GE(r.views.size(), 4u) << "the scenario's changes need four views";
  EXPECT_FALSE(r.views[0].planned.has_value()) << "the first view is the scenario's";
  for (std::size_t k = 1; k < r.views.size(); ++k) {
    const ViewResult& v = r.views[k];
    ASSERT_TRUE(v.planned.has_value()) << k;
    ASSERT_LT(v.planned->candidate_index, candidates.size()) << k;
    const nbv::Candidate& c = candidates[v.planned->candidate_index];
    EXPECT_EQ(v.label, c.label);
    EXPECT_EQ(v.planned->candidate, c.label);
    EXPECT_LT((v.q_rad - c.q_rad).norm(), 1e-12) << k;
    EXPECT_NO_THROW(robot::checkJointLimits(robot.robot, v.q_rad)) << k;
    const ReachedView reached = viewFromJoints(robot, v.q_rad);
    EXPECT_LT((reached.T_world_cam.matrix() - c.T_world_cam.matrix()).norm(), 1e-6) << k;
    EXPECT_LT((reached.T_world_cam.matrix() - v.T_world_cam.matrix()).norm(), 1e-9) << k;
    EXPECT_NEAR(v.planned->terms.total,
                v.planned->terms.waiting + v.planned->terms.unrecognised + v.planned->terms.predicted +
                    v.planned->terms.unseen_table + v.planned->terms.stale - v.planned->terms.travel,
                1e-9);
  }
}

// The exploration ends (the plan's stop or the budget), takes every change, and the world passes
// validate() after every view.
TEST_F(SimExplore, StopsAndKeepsTheWorldValidAfterEveryView) {
  const Scenario s = loadScenario(kSource / "data" / "scenarios" / "explore_arm.json");
  ExploreParams p = params();
  std::size_t seen = 0;
  p.on_view = [&](const ViewResult& v, const brep::BRep& world) {
    EXPECT_EQ(v.view, seen++);
    const auto violations = world.validate();
    EXPECT_TRUE(violations.empty()) << "view " << v.view << ": " << violations.front().message;
  };
  const ScenarioResult r = runner_->explore(s, p);
  EXPECT_EQ(seen, r.views.size());
  EXPECT_GE(r.views.size(), 4u) << "stopped before the scenario's last change: " << r.stopped;
  EXPECT_LE(r.views.size(), p.budget);
  ASSERT_FALSE(r.stopped.empty());
  // Which of the two ends it took depends on the planner's scores; the stop itself is held by
  // StopsWhenNothingIsLeftToDecide below.
  if (r.views.size() < p.budget) {
    EXPECT_EQ(r.stopped.rfind("planner: ", 0), 0u) << r.stopped;
  } else {
    EXPECT_EQ(r.stopped, fmt::format("view budget of {} reached", p.budget));
  }
  EXPECT_EQ(r.views.back().ghost_faces, 0u) << "the arm and the removed prism are gone";
  // The scenario's changes went with the views they are listed for.
  EXPECT_FALSE(r.views[0].tally.contains("arm"));
  EXPECT_TRUE(r.views[1].tally.contains("arm")) << "the arm of step 1 is in no face of view 1";
  EXPECT_TRUE(std::none_of(r.present.begin(), r.present.end(),
                           [](const PlacedObject& placed) { return placed.object == "b"; }));
  EXPECT_TRUE(std::any_of(r.views[2].recognitions.begin(), r.views[2].recognitions.end(), [](const std::string& line) {
    return line.find("(b)") != std::string::npos;
  })) << "the prism is there until step 3";
  // result.json keeps facet run's shape, with the choice per planned view.
  const nlohmann::json j = r.toJson();
  EXPECT_EQ(j["stopped"], r.stopped);
  EXPECT_FALSE(j["views"][0].contains("planned"));
  for (std::size_t k = 1; k < r.views.size(); ++k) {
    EXPECT_TRUE(j["views"][k].contains("ghost_faces"));
    EXPECT_EQ(j["views"][k]["planned"]["candidate"], r.views[k].label);
    EXPECT_TRUE(j["views"][k]["planned"]["score"].contains("unseen_table"));
    EXPECT_TRUE(j["views"][k]["planned"]["score"].contains("stale"));
  }
}

// The random baseline: exactly the budget, candidates without repetition, the same draws for the same seed.
TEST_F(SimExplore, RandomBaselineDrawsDistinctCandidatesReproducibly) {
  const Scenario s = cubeBehindPanel();
  ExploreParams p = params(3);
  p.mode = ExploreMode::kRandom;
  const ScenarioResult a = runner_->explore(s, p);
  const ScenarioResult b = runner_->explore(s, p);
  ASSERT_EQ(a.views.size(), 3u);
  EXPECT_EQ(a.stopped, "view budget of 3 reached");
  std::set<std::size_t> drawn;
  for (std::size_t k = 1; k < a.views.size(); ++k) {
    ASSERT_TRUE(a.views[k].planned && a.views[k].planned->random);
    EXPECT_TRUE(drawn.insert(a.views[k].planned->candidate_index).second) << "candidate drawn twice";
    EXPECT_EQ(a.views[k].planned->candidate_index, b.views[k].planned->candidate_index) << "same seed, other draws";
  }
  p.random_seed = 2;
  const ScenarioResult c = runner_->explore(s, p);
  EXPECT_TRUE(c.views[1].label != a.views[1].label || c.views[2].label != a.views[2].label)
      << "the seed changes nothing";
}

TEST_F(SimExplore, BudgetBelowTheScenariosChangesIsAClearError) {
  const Scenario s = loadScenario(kSource / "data" / "scenarios" / "explore_arm.json");
  try {
    runner_->explore(s, params(3));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("explore budget 3 is below the 4 views the scenario's changes need"),
              std::string::npos)
        << e.what();
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
  }
}

// The planned format: the first view with a pose, later steps with changes only; `facet run` refuses it.
TEST(SimExploreScenario, PlannedScenariosParseRoundTripAndAreRefusedByRun) {
  const Scenario s = loadScenario(kSource / "data" / "scenarios" / "explore_arm.json");
  EXPECT_EQ(s.mode, ViewMode::kPlanned);
  ASSERT_EQ(s.views.size(), 4u);
  EXPECT_TRUE(s.views[0].hasPose());
  for (std::size_t k = 1; k < 4; ++k) EXPECT_FALSE(s.views[k].hasPose()) << k;
  EXPECT_EQ(s.views[1].changes.size(), 1u);
  EXPECT_EQ(s.views[3].changes.front().op, Change::Op::kRemove);
  const Scenario back = parseScenario(toJson(s), "mem");
  EXPECT_EQ(toJson(back), toJson(s));
  EXPECT_EQ(back.mode, ViewMode::kPlanned);
  EXPECT_EQ(parseScenario(toJson(validationScenarios().front()), "mem").mode, ViewMode::kFixed);

  RunParams p = loadRunParams(kSource / "calib");
  p.recognizer = RecognizerKind::kOracle;
  Runner runner(p, loadDatabase(kSource / "data"));
  try {
    runner.run(s);
    FAIL() << "a planned scenario ran as a fixed one";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("explore_arm: mode 'planned'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("facet explore"), std::string::npos) << e.what();
  }
}

TEST(SimExploreScenario, BadPlannedFieldsAreNamed) {
  auto error = [](const std::string& text) { return facet::testing::errorOf([&] { parseScenario(text, "my.json"); }); };
  const std::string first = R"({"eye": [0, -0.3, 0.45], "target": [0, 0.15, 0]})";
  EXPECT_NE(error(R"({"name": "x", "mode": "guided", "objects": [], "views": [)" + first + "]}")
                .find("my.json: mode 'guided' is not one of fixed, planned"),
            std::string::npos);
  EXPECT_NE(error(R"({"name": "x", "mode": "planned", "objects": [], "views": [)" + first + ", " + first + "]}")
                .find("my.json: views[1]: 'eye' does not apply: in a planned scenario"),
            std::string::npos);
  EXPECT_NE(error(R"({"name": "x", "mode": "planned", "objects": [], "views": [)" + first +
                  R"(, {"expect": {"arm_gone": true}}]})")
                .find("views[1]: 'expect' does not apply"),
            std::string::npos);
  EXPECT_NE(error(R"({"name": "x", "mode": "planned", "objects": [], "views": [{"changes": []}]})")
                .find("views[0]: give either 'eye'"),
            std::string::npos)
      << "the first view needs a pose";
  EXPECT_NE(error(R"({"name": "x", "objects": [], "views": [)" + first + R"(, {"changes": []}]})")
                .find("views[1]: give either 'eye'"),
            std::string::npos)
      << "a fixed scenario's views all need one";
}

// Views until recognised: from the last change on, the first view after which every present
// placement has a right hypothesis.
TEST(SimExploreScenario, ViewsUntilRecognisedCountsFromTheLastChange) {
  Scenario s;
  s.views.resize(4);
  s.views[2].changes.push_back(Change{});
  ScenarioResult r;
  r.views.resize(5);
  const auto score = [](std::size_t present, std::size_t found, std::size_t early) {
    RecognitionScore x;
    x.present = present;
    x.found = found;
    x.found_early = early;
    return x;
  };
  r.views[0].recognition = score(3, 3, 0);  // all recognised before the change: does not count
  r.views[1].recognition = score(3, 3, 0);
  r.views[2].recognition = score(4, 2, 1);
  r.views[3].recognition = score(4, 3, 1);  // every one, one of them not yet recognisable
  r.views[4].recognition = score(4, 4, 0);
  EXPECT_EQ(viewsUntilRecognised(r, s), std::optional<std::size_t>(4));
  r.views[3].recognition = score(4, 3, 0);
  EXPECT_EQ(viewsUntilRecognised(r, s), std::optional<std::size_t>(5));
  r.views[4].recognition = score(4, 2, 0);
  EXPECT_FALSE(viewsUntilRecognised(r, s).has_value());
  // Without the curved objects: one of view 3's four is a can nobody found, so its three polyhedral
  // placements, all found, count; a found can counts on neither side.
  r.views[3].recognition.present_curved = 1;
  EXPECT_FALSE(viewsUntilRecognised(r, s).has_value());
  EXPECT_EQ(viewsUntilRecognised(r, s, Curved::kLeftOut), std::optional<std::size_t>(4));
  r.views[3].recognition = score(4, 3, 0);
  r.views[3].recognition.present_curved = 1;
  r.views[3].recognition.claimed_curved = 1;  // the can is the one found: a polyhedral one is missing
  EXPECT_FALSE(viewsUntilRecognised(r, s, Curved::kLeftOut).has_value());
}

}  // namespace
}  // namespace facet::sim
