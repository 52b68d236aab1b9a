// Simulation: object database, scenes, the simulated N10, reachable views, scenario files, and the
// validation scenarios and one evaluation scene run through the whole pipeline.
#include <gtest/gtest.h>

#include <filesystem>
#include <numbers>

#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/sim/run.hpp"

namespace facet::sim {
namespace {

const std::filesystem::path kSource = FACET_SOURCE_DIR;

RunParams testParams() { return loadRunParams(kSource / "calib"); }

TEST(SimObjects, TwentyFiveValidClosedNamedObjectsMatchingTheStoredFiles) {
  const auto objects = builtinObjects();
  ASSERT_EQ(objects.size(), 25u);
  std::size_t min_faces = 1000, max_faces = 0, with_holes = 0;
  for (const auto& m : objects) {
    EXPECT_FALSE(m.name.empty());
    EXPECT_TRUE(m.brep.validate().empty()) << m.name;
    for (const auto& he : m.brep.halfedges()) EXPECT_NE(he.twin, brep::kInvalid) << m.name << " is not closed";
    min_faces = std::min(min_faces, m.brep.faces().size());
    max_faces = std::max(max_faces, m.brep.faces().size());
    bool holes = false;
    for (const auto& f : m.brep.faces()) holes = holes || !f.holes.empty();
    with_holes += holes ? 1 : 0;
  }
  EXPECT_LE(min_faces, 5u);
  EXPECT_GE(max_faces, 30u);
  EXPECT_GE(with_holes, 3u);
  const auto stored = loadObjects(kSource / "data" / "objects");
  ASSERT_EQ(stored.size(), objects.size());
  for (std::size_t i = 0; i < objects.size(); ++i) {
    EXPECT_EQ(stored[i].name, objects[i].name);
    EXPECT_EQ(stored[i].brep.faces().size(), objects[i].brep.faces().size()) << objects[i].name;
  }
}

TEST(SimScene, RandomScenesDoNotOverlapAndAreDeterministic) {
  const auto db = builtinObjects();
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const auto a = randomObjects(db, 8, seed);
    const auto b = randomObjects(db, 8, seed);
    ASSERT_EQ(a.size(), 8u);
    SceneState state;
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].model, b[i].model);
      EXPECT_DOUBLE_EQ(a[i].pose.x_m, b[i].pose.x_m);
      EXPECT_TRUE(isFree(state, db, a[i].model, a[i].pose)) << "seed " << seed << " object " << i;
      state.objects.push_back(a[i]);
    }
    EXPECT_NO_THROW(buildTruth(state, db));
  }
}

TEST(SimSensor, StereoShadowGrazingBordersAndNoiseGrowingWithDepth) {
  const auto db = builtinObjects();
  SceneState state;
  state.objects = {{"a", "box_tall", {0.0, 0.1, 0.0}, 0}};
  const TruthScene truth = buildTruth(state, db);
  SimSensorConfig cfg = nominalSimSensor();
  cfg.params.speckle_fraction = 0;
  cfg.params.dropout_blobs = 0;
  SimulatedN10 n10(cfg);
  const Eigen::Isometry3d T = lookAt({0.0, -0.45, 0.5}, {0.0, 0.1, 0.0});
  const Capture cap = n10.capture(truth.brep, T, 3);
  const gpu::Projection p = n10.render(truth.brep, T, [] { sensor::SensorLimits l; l.min_face_pixels = 0; return l; }());
  std::size_t shadow = 0, shadow_kept = 0, surface = 0;
  double err_near = 0, err_far = 0;
  std::size_t n_near = 0, n_far = 0;
  for (std::size_t k = 0; k < p.face_id.size(); ++k) {
    if (p.face_id[k] == brep::kNoFace) continue;
    ++surface;
    const bool kept = recon::OrganizedCloud::valid(cap.cloud.points[k]);
    if (p.flags[k] & (gpu::kStereoShadow | gpu::kGrazing)) {
      ++shadow;
      shadow_kept += kept ? 1 : 0;
    }
    if (kept) {
      const double e = std::abs(static_cast<double>(cap.cloud.points[k].z() - p.depth_m[k]));
      if (p.depth_m[k] < 0.65) err_near += e * e, ++n_near;
      if (p.depth_m[k] > 0.85) err_far += e * e, ++n_far;
    }
  }
  EXPECT_GT(shadow, 500u) << "the box casts a stereo shadow on the table";
  EXPECT_EQ(shadow_kept, 0u);
  EXPECT_LT(cap.measured, surface);
  ASSERT_GT(n_near, 1000u);
  ASSERT_GT(n_far, 1000u);
  EXPECT_GT(std::sqrt(err_far / static_cast<double>(n_far)), 1.3 * std::sqrt(err_near / static_cast<double>(n_near)));
  EXPECT_TRUE(cap.cloud.intrinsics.has_value());
}

TEST(SimViews, PosesGoThroughKinematicsAndHandEye) {
  const RobotSetup robot = loadRobotSetup(kSource / "calib");
  EXPECT_FALSE(robot.hand_eye_file.empty());
  for (const auto& v : standardViews()) {
    const ReachedView r = reachView(robot, *v.eye, *v.target, v.label);
    const Eigen::Isometry3d T = robot.T_world_base * calib::forwardKinematics(robot.robot, r.q_rad) * robot.T_flange_cam;
    EXPECT_LT((T.translation() - *v.eye).norm(), 1e-3) << v.label;
    EXPECT_LT((T.matrix() - r.T_world_cam.matrix()).norm(), 1e-9) << v.label;
    EXPECT_NO_THROW(calib::checkJointLimits(robot.robot, r.q_rad));
  }
  EXPECT_THROW(reachView(robot, {0.0, 0.9, 0.5}, {0.0, 0.0, 0.0}), Error);  // beyond the far table edge
}

TEST(SimScenario, FilesRoundTripAndBadFieldsAreNamed) {
  for (const auto& s : validationScenarios()) {
    const Scenario back = parseScenario(toJson(s), "mem");
    EXPECT_EQ(back.views.size(), s.views.size());
    EXPECT_EQ(toJson(back), toJson(s));
    EXPECT_NO_THROW(loadScenario(kSource / "data" / "scenarios" / (s.name + ".json")));
  }
  auto error = [](const std::string& text) {
    try {
      parseScenario(text, "my.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error(R"({"objects": [], "views": []})").find("'name'"), std::string::npos);
  EXPECT_NE(error(R"({"name": "x", "objects": [{"id": "a", "model": "cube_60", "x_m": 0}], "views": [{"eye": [0,0,1], "target": [0,0,0]}]})")
                .find("objects[0]: missing field 'y_m'"),
            std::string::npos);
  EXPECT_NE(error(R"({"name": "x", "objects": [], "views": [{"eye": [0,0,1], "target": [0,0,0], "changes": [{"op": "explode"}]}]})")
                .find("views[0]: changes[0]: op 'explode'"),
            std::string::npos);
}

TEST(SimRecognizer, RecognisesOnlyWhatTheWorldModelHolds) {
  const auto db = builtinObjects();
  SceneState state;
  state.objects = {{"a", "box_flat", {0.1, 0.0, 0.3}, 0}, {"b", "hex_prism", {-0.2, 0.1, 0.0}, 0}};
  const TruthScene truth = buildTruth(state, db);
  std::vector<brep::FaceInput> faces{tableFace(state.table)};
  for (auto f : truth.objects[0].faces_world.faceInputs()) {  // only a's faces are in this "world"
    f.id = 100 + *f.id;
    faces.push_back(f);
  }
  const brep::BRep world = brep::BRep::build(faces);
  RecognizerParams params;
  params.miss_rate = 0.0;
  SimulatedRecognizer rec(params);
  const auto hyps = rec.recognise(world, truth.objects, {}, 1);
  ASSERT_EQ(hyps.size(), 1u);
  EXPECT_EQ(hyps[0].model, "box_flat");
  EXPECT_LT((hyps[0].T_world_model.translation() - truth.objects[0].T_world_object.translation()).norm(), 0.01);
  params.miss_rate = 1.0;
  EXPECT_TRUE(SimulatedRecognizer(params).recognise(world, truth.objects, {}, 1).empty());
}

// The paper's validation (4.2): every scenario meets its expected sets, view by view.
class SimValidation : public ::testing::TestWithParam<std::string> {};

TEST_P(SimValidation, ScenarioMeetsItsExpectedSets) {
  const Scenario s = loadScenario(kSource / "data" / "scenarios" / (GetParam() + ".json"));
  Runner runner(testParams(), loadDatabase(kSource / "data"));
  const ScenarioResult r = runner.run(s);
  ASSERT_EQ(r.views.size(), s.views.size());
  std::size_t checks = 0;
  for (std::size_t k = 0; k < s.views.size(); ++k) {
    checks += s.views[k].expect.empty() ? 0 : 1;
    for (const auto& f : r.views[k].failures) ADD_FAILURE() << GetParam() << " view " << k << ": " << f;
  }
  EXPECT_GE(checks, 1u) << "a validation scenario must state what it expects";
  EXPECT_TRUE(r.world.validate().empty());
  EXPECT_EQ(r.views.back().ghost_faces, 0u);
}

INSTANTIATE_TEST_SUITE_P(Paper, SimValidation,
                         ::testing::Values("unwanted_signal", "removed", "occluded_then_removed", "added", "validated"));

// The paper's evaluation (4.1) on one scene with a fixed seed: nothing left unexplained, no ghosts.
TEST(SimEvaluation, SceneOneSeedOneHasNoResidualAndNoGhosts) {
  const auto db = loadDatabase(kSource / "data");
  Runner runner(testParams(), db);
  const auto scenes = evaluationScenes(kSource / "data", db, 1);
  const EvaluationResult e = evaluate(runner, scenes, {1});
  for (const auto& n : e.total.notes) std::printf("  %s\n", n.c_str());
  EXPECT_GT(e.total.dynamic_faces, 10u);
  EXPECT_GT(e.total.static_faces, 10u);
  EXPECT_EQ(e.total.residual, 0u);
  EXPECT_EQ(e.total.ghost_faces, 0u);
}

}  // namespace
}  // namespace facet::sim
