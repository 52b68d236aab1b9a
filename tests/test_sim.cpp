// Simulation: object database, scenes, the simulated N10, reachable views, scenario files, and the
// validation scenarios and one evaluation scene run through the whole pipeline.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <numbers>
#include <ostream>
#include <set>
#include <unistd.h>

#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/sim/run.hpp"
#include "test_util.hpp"

namespace facet::sim {
namespace {

const std::filesystem::path kSource = FACET_SOURCE_DIR;

// The tests here assert the oracle's behaviour (the simulated recogniser from the ground truth); the
// facet recogniser's runs are tested in test_sim_recog.cpp.
RunParams testParams() {
  RunParams p = loadRunParams(kSource / "calib");
  p.recognizer = RecognizerKind::kOracle;
  return p;
}

TEST(SimObjects, TwentyEightValidClosedNamedObjectsMatchingTheStoredFiles) {
  const auto objects = builtinObjects();
  ASSERT_EQ(objects.size(), 28u);  // 25 polyhedral (the paper's kind) + can, mug, bowl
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
  const auto stored = brep::ObjectDatabase::load(kSource / "data" / "objects");
  ASSERT_EQ(stored.size(), objects.size());
  for (std::size_t i = 0; i < objects.size(); ++i) {
    EXPECT_EQ(stored[i].name, objects[i].name);
    EXPECT_EQ(stored[i].brep.faces().size(), objects[i].brep.faces().size()) << objects[i].name;
    EXPECT_EQ(stored[i].curved, objects[i].curved) << objects[i].name;
  }
}

// Euler–Poincaré for a closed B-Rep with inner loops: V − E + F − (L − F) = 2 (S − G).
int eulerPoincare(const brep::BRep& b) {
  const auto v = static_cast<int>(b.vertices().size()), e = static_cast<int>(b.numEdges());
  const auto f = static_cast<int>(b.faces().size()), l = static_cast<int>(b.loops().size());
  return v - e + f - (l - f);
}

// Curved objects, tessellated finely, closed valid solids, stored as built.
TEST(SimObjects, CurvedObjectsAreFinelyTessellatedClosedSolidsThatRoundTrip) {
  const auto objects = builtinObjects();
  const auto stored = brep::ObjectDatabase::load(kSource / "data" / "objects");
  const std::filesystem::path tmp = std::filesystem::path(::testing::TempDir()) / "facet_curved_objects";
  std::filesystem::remove_all(tmp);
  brep::ObjectDatabase curved;
  for (const auto& m : objects) {
    if (m.curved) curved.add(m);
  }
  ASSERT_EQ(curved.size(), 3u);
  curved.save(tmp);
  const auto reloaded = brep::ObjectDatabase::load(tmp);
  ASSERT_EQ(reloaded.size(), 3u);
  // Genus: a can and a bowl are spheres topologically, the mug's handle makes a through hole.
  const std::map<std::string, int> genus{{"can", 0}, {"mug", 1}, {"bowl", 0}};
  for (std::size_t i = 0; i < curved.size(); ++i) {
    const brep::ObjectModel& m = curved[i];
    ASSERT_TRUE(genus.contains(m.name)) << m.name;
    EXPECT_TRUE(m.brep.validate().empty()) << m.name;
    for (const auto& he : m.brep.halfedges()) ASSERT_NE(he.twin, brep::kInvalid) << m.name << " is not closed";
    EXPECT_EQ(eulerPoincare(m.brep), 2 * (1 - genus.at(m.name))) << m.name;
    std::size_t around = 0;  // facets of the curved walls (not horizontal)
    for (const auto& f : m.brep.faces()) around += std::abs(f.plane.normal.z()) < 0.999 ? 1 : 0;
    EXPECT_GE(around, 32u) << m.name << ": tessellated too coarsely to be segmented differently from view to view";
    // What the simulation sees of it: everything but the foot (the mug's handle underside included).
    EXPECT_EQ(visibleFaceInputs(m.brep).size(), m.brep.faces().size() - 1) << m.name;
    for (const auto* other : {&stored.at(m.name), &reloaded[i]}) {
      EXPECT_TRUE(other->curved) << m.name;
      ASSERT_EQ(other->brep.faces().size(), m.brep.faces().size()) << m.name;
      ASSERT_EQ(other->brep.vertices().size(), m.brep.vertices().size()) << m.name;
      for (std::size_t k = 0; k < m.brep.vertices().size(); ++k)
        EXPECT_LT((other->brep.vertices()[k].position - m.brep.vertices()[k].position).norm(), 1e-9)
            << m.name << " vertex " << k;
      EXPECT_EQ(eulerPoincare(other->brep), eulerPoincare(m.brep)) << m.name;
      EXPECT_NEAR(other->radius_m, m.radius_m, 1e-12) << m.name;
      EXPECT_NEAR(other->height_m, m.height_m, 1e-12) << m.name;
    }
  }
  std::filesystem::remove_all(tmp);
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
  const scene::Projection p = n10.render(truth.brep, T, [] {
    sensor::SensorLimits l;
    l.min_face_pixels = 0;
    return l;
  }());
  std::size_t shadow = 0, shadow_kept = 0, surface = 0;
  double err_near = 0, err_far = 0;
  std::size_t n_near = 0, n_far = 0;
  for (std::size_t k = 0; k < p.face_id.size(); ++k) {
    if (p.face_id[k] == brep::kNoFace) continue;
    ++surface;
    const bool kept = recon::OrganizedCloud::valid(cap.cloud.points[k]);
    if (p.flags[k] & (scene::kStereoShadow | scene::kGrazing)) {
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

// Robust σ of the depth residuals of a capture over pixels whose true depth lies in [z_lo, z_hi]:
// 1.4826 · median |residual| (speckles do not inflate it).
double robustDepthSigma(const Capture& cap, const scene::Projection& p, double z_lo, double z_hi, std::size_t& n) {
  std::vector<double> abs_res;
  for (std::size_t k = 0; k < p.face_id.size(); ++k) {
    if (p.face_id[k] == brep::kNoFace || !recon::OrganizedCloud::valid(cap.cloud.points[k])) continue;
    if (p.depth_m[k] < z_lo || p.depth_m[k] > z_hi) continue;
    abs_res.push_back(std::abs(static_cast<double>(cap.cloud.points[k].z() - p.depth_m[k])));
  }
  n = abs_res.size();
  if (abs_res.empty()) return 0.0;
  std::nth_element(abs_res.begin(), abs_res.begin() + static_cast<std::ptrdiff_t>(abs_res.size() / 2), abs_res.end());
  return 1.4826 * abs_res[abs_res.size() / 2];
}

// A consumer depth camera beside the N10 (calib/sim_consumer.json), σ ≈ 1–3 mm at 0.6 m and
// holes at grazing surfaces, measured on simulated captures of the bare table.
TEST(SimSensor, ConsumerCameraIsNoisierAtSixtyCentimetresAndLosesGrazingSurfaces) {
  const SimSensorConfig consumer = loadSimSensorConfig(kSource / "calib" / "sim_consumer.json");
  const SimSensorConfig n10 = loadSimSensorConfig(kSource / "calib" / "sim_n10.json");
  EXPECT_EQ(consumer.name, "consumer");
  EXPECT_EQ(n10.name, "n10");
  EXPECT_EQ(loadRunParams(kSource / "calib", "consumer").sensor.name, "consumer");
  EXPECT_EQ(loadRunParams(kSource / "calib").sensor.name, "n10");
  EXPECT_EQ(loadRunParams(kSource / "calib", (kSource / "calib" / "sim_consumer.json").string()).sensor.name,
            "consumer");
  EXPECT_THROW(loadRunParams(kSource / "calib", "no_such_camera"), Error);
  // The N10 keeps its behaviour: no grazing loss beyond the sensor's own limit.
  EXPECT_EQ(n10.params.incidence_max_deg, 0.0);
  EXPECT_EQ(n10.params.incidence_ramp_deg, 0.0);

  const auto db = builtinObjects();
  SceneState bare;  // the table only
  const TruthScene truth = buildTruth(bare, db);
  sensor::SensorLimits limits;
  limits.min_face_pixels = 0;
  SimulatedN10 cam_consumer(consumer), cam_n10(n10);
  // Nearly straight down from 0.6 m: the table at 0.6 m depth across the image centre.
  const Eigen::Isometry3d T_down = lookAt({0.0, -0.02, 0.6}, {0.0, 0.0, 0.0});
  const scene::Projection p_down = cam_n10.render(truth.brep, T_down, limits);
  std::size_t n_c = 0, n_n = 0;
  const double sigma_consumer = robustDepthSigma(cam_consumer.capture(truth.brep, T_down, 5), p_down, 0.59, 0.61, n_c);
  const double sigma_n10 = robustDepthSigma(cam_n10.capture(truth.brep, T_down, 5), p_down, 0.59, 0.61, n_n);
  ASSERT_GT(n_c, 1000u);
  ASSERT_GT(n_n, 1000u);
  EXPECT_GE(sigma_consumer, 0.001) << "consumer sigma at 0.6 m";
  EXPECT_LE(sigma_consumer, 0.003) << "consumer sigma at 0.6 m";
  EXPECT_LT(sigma_n10, 0.0005) << "N10 sigma at 0.6 m (4 clouds averaged)";
  EXPECT_GT(sigma_consumer, 3.0 * sigma_n10);
  std::printf("  depth sigma at 0.6 m: consumer %.2f mm, N10 %.2f mm\n", 1e3 * sigma_consumer, 1e3 * sigma_n10);

  // A low view: the far table is seen at grazing incidence. Share of the table pixels the sensor's
  // limits call measurable that are measured, by incidence band.
  const Eigen::Isometry3d T_low = lookAt({0.0, -0.40, 0.40}, {0.0, 0.20, 0.0});  // incidence 35°–78°
  const scene::Projection p_low = cam_n10.render(truth.brep, T_low, limits);
  const auto& K = n10.sensor.camera.left;
  // The measurable table pixels of the low view in an incidence band (the same for every capture).
  auto band = [&](double lo_deg, double hi_deg) {
    std::vector<std::size_t> pixels;
    for (int j = 0; j < p_low.height; ++j) {
      for (int i = 0; i < p_low.width; ++i) {
        const std::size_t k = p_low.index(i, j);
        if (p_low.face_id[k] == brep::kNoFace || !p_low.measurable(k)) continue;
        const Eigen::Vector3d ray =
            T_low.linear() * Eigen::Vector3d((i - K.cx) / K.fx, (j - K.cy) / K.fy, 1.0).normalized();
        const double inc_deg = std::acos(std::min(1.0, std::abs(ray.z()))) * 180.0 / std::numbers::pi;
        if (inc_deg >= lo_deg && inc_deg < hi_deg) pixels.push_back(k);
      }
    }
    return pixels;
  };
  const auto near = band(35, 44), graze = band(50, 57), beyond = band(58.5, 60);
  ASSERT_GT(near.size(), 200u) << "the low view must see the table at 35-44 deg incidence";
  ASSERT_GT(graze.size(), 200u) << "the low view must see the table at 50-57 deg incidence";
  ASSERT_GT(beyond.size(), 200u) << "the low view must see the table at 58.5-60 deg incidence";
  auto measuredShare = [&](const Capture& cap, const std::vector<std::size_t>& pixels) {
    const auto measured = std::count_if(
        pixels.begin(), pixels.end(), [&](std::size_t k) { return recon::OrganizedCloud::valid(cap.cloud.points[k]); });
    return static_cast<double>(measured) / static_cast<double>(pixels.size());
  };
  const Capture low_consumer = cam_consumer.capture(truth.brep, T_low, 7),
                low_n10 = cam_n10.capture(truth.brep, T_low, 7);
  const double near_c = measuredShare(low_consumer, near), near_n = measuredShare(low_n10, near);
  const double graze_c = measuredShare(low_consumer, graze), graze_n = measuredShare(low_n10, graze);
  const double beyond_c = measuredShare(low_consumer, beyond), beyond_n = measuredShare(low_n10, beyond);
  std::printf(
      "  measured share of the table: 35-44 deg consumer %.2f / N10 %.2f, 50-57 deg %.2f / %.2f, 58.5-60 deg %.2f / "
      "%.2f\n",
      near_c, near_n, graze_c, graze_n, beyond_c, beyond_n);
  EXPECT_GT(graze_n, 0.85) << "the N10 measures the table up to its 60 degree limit";
  EXPECT_GT(beyond_n, 0.0) << "the N10 measures the table just below its 60 degree limit";
  EXPECT_GT(near_c, 0.8) << "the consumer camera measures the table where it is not grazing";
  EXPECT_LT(graze_c, 0.6 * graze_n) << "holes open in the consumer camera's grazing band";
  EXPECT_EQ(beyond_c, 0.0) << "nothing beyond the consumer camera's own incidence limit";
  // The hard limit alone (no ramp) cuts beyond it and keeps the band below it.
  SimSensorConfig hard = consumer;
  hard.params.incidence_ramp_deg = 0.0;
  SimulatedN10 cam_hard(hard);
  const Capture low_hard = cam_hard.capture(truth.brep, T_low, 7);
  EXPECT_EQ(measuredShare(low_hard, beyond), 0.0) << "hard incidence limit";
  EXPECT_GT(measuredShare(low_hard, graze), 0.8) << "hard incidence limit only";
  // An incidence limit at or above the sensor's changes nothing: the N10's capture, pixel for pixel.
  SimSensorConfig n10_limit = n10;
  n10_limit.params.incidence_max_deg = 60.0;
  SimulatedN10 cam_n10_limit(n10_limit);
  const Capture low_n10_limit = cam_n10_limit.capture(truth.brep, T_low, 7);
  ASSERT_EQ(low_n10_limit.measured, low_n10.measured);
  for (std::size_t k = 0; k < low_n10.cloud.points.size(); k += 97) {
    const bool a = recon::OrganizedCloud::valid(low_n10.cloud.points[k]),
               b = recon::OrganizedCloud::valid(low_n10_limit.cloud.points[k]);
    ASSERT_EQ(a, b) << k;
    if (a) {
      EXPECT_EQ(low_n10.cloud.points[k].z(), low_n10_limit.cloud.points[k].z()) << k;
    }
  }
}

TEST(SimViews, PosesGoThroughKinematicsAndHandEye) {
  const RobotSetup robot = loadRobotSetup(kSource / "calib");
  EXPECT_FALSE(robot.hand_eye_file.empty());
  for (const auto& v : standardViews()) {
    const ReachedView r = reachView(robot, *v.eye, *v.target, v.label);
    const Eigen::Isometry3d T =
        robot.T_world_base * robot::forwardKinematics(robot.robot, r.q_rad) * robot.T_flange_cam;
    EXPECT_LT((T.translation() - *v.eye).norm(), 1e-3) << v.label;
    EXPECT_LT((T.matrix() - r.T_world_cam.matrix()).norm(), 1e-9) << v.label;
    EXPECT_NO_THROW(robot::checkJointLimits(robot.robot, r.q_rad));
  }
  EXPECT_THROW(reachView(robot, {0.0, 0.9, 0.5}, {0.0, 0.0, 0.0}), Error);  // beyond the far table edge
}

// The stored evaluation scenes are what evaluationScene builds, and curved objects are in
// at least three of them, with their changes.
TEST(SimScenario, EvaluationScenesMatchTheStoredFilesAndThreeHoldCurvedObjects) {
  const auto db = loadDatabase(kSource / "data");
  std::size_t with_curved = 0;
  std::set<Change::Op> curved_changes;
  auto isCurved = [&](const std::string& model) { return db.at(model).curved; };
  for (int i = 0; i < 5; ++i) {
    const Scenario built = evaluationScene(i, db, static_cast<std::uint64_t>(i + 1));
    const Scenario stored = loadScenario(kSource / "data" / "scenarios" / fmt::format("eval_{}.json", i + 1));
    ASSERT_EQ(built.objects.size(), stored.objects.size()) << built.name;
    std::map<std::string, std::string> model_of;
    bool curved = false;
    for (std::size_t k = 0; k < built.objects.size(); ++k) {
      EXPECT_EQ(built.objects[k].model, stored.objects[k].model) << built.name;
      EXPECT_NEAR(built.objects[k].pose.x_m, stored.objects[k].pose.x_m, 1e-9) << built.name;
      EXPECT_NEAR(built.objects[k].pose.yaw_rad, stored.objects[k].pose.yaw_rad, 1e-9) << built.name;
      model_of[built.objects[k].id] = built.objects[k].model;
      curved = curved || isCurved(built.objects[k].model);
    }
    ASSERT_EQ(built.views.size(), stored.views.size()) << built.name;
    for (std::size_t v = 0; v < built.views.size(); ++v) {
      ASSERT_EQ(built.views[v].changes.size(), stored.views[v].changes.size()) << built.name << " view " << v;
      for (std::size_t c = 0; c < built.views[v].changes.size(); ++c) {
        const Change& a = built.views[v].changes[c];
        EXPECT_EQ(a.object, stored.views[v].changes[c].object) << built.name;
        EXPECT_NEAR(a.pose.x_m, stored.views[v].changes[c].pose.x_m, 1e-9) << built.name;
        if (a.op == Change::Op::kAdd) model_of[a.object] = a.model;
        if (model_of.contains(a.object) && isCurved(model_of[a.object])) {
          curved = true;
          curved_changes.insert(a.op);
        }
      }
    }
    with_curved += curved ? 1 : 0;
  }
  EXPECT_GE(with_curved, 3u);
  EXPECT_TRUE(curved_changes.contains(Change::Op::kMove));
  EXPECT_TRUE(curved_changes.contains(Change::Op::kRemove));
  EXPECT_TRUE(curved_changes.contains(Change::Op::kAdd));
}

TEST(SimScenario, FilesRoundTripAndBadFieldsAreNamed) {
  for (const auto& s : validationScenarios()) {
    const Scenario back = parseScenario(toJson(s), "mem");
    EXPECT_EQ(back.views.size(), s.views.size());
    EXPECT_EQ(toJson(back), toJson(s));
    EXPECT_NO_THROW(loadScenario(kSource / "data" / "scenarios" / (s.name + ".json")));
  }
  auto error = [](const std::string& text) { return facet::testing::errorOf([&] { parseScenario(text, "my.json"); }); };
  EXPECT_NE(error(R"({"objects": [], "views": []})").find("'name'"), std::string::npos);
  EXPECT_NE(
      error(
          R"({"name": "x", "objects": [{"id": "a", "model": "cube_60", "x_m": 0}], "views": [{"eye": [0,0,1], "target": [0,0,0]}]})")
          .find("objects[0]: missing field 'y_m'"),
      std::string::npos);
  EXPECT_NE(
      error(
          R"({"name": "x", "objects": [], "views": [{"eye": [0,0,1], "target": [0,0,0], "changes": [{"op": "explode"}]}]})")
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
  OracleParams params;
  params.miss_rate = 0.0;
  SimulatedRecognizer rec(params);
  const auto hyps = rec.recognize(world, truth.objects, {}, 1);
  ASSERT_EQ(hyps.size(), 1u);
  EXPECT_EQ(hyps[0].model, "box_flat");
  EXPECT_LT((hyps[0].T_world_model.translation() - truth.objects[0].T_world_object.translation()).norm(), 0.01);
  params.miss_rate = 1.0;
  EXPECT_TRUE(SimulatedRecognizer(params).recognize(world, truth.objects, {}, 1).empty());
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
  EXPECT_EQ(r.views.back().unexplained_faces, 0u) << "every final face has one owner by the bookkeeping";
}

// The evaluation's false removals (deleted faces of the table or of objects unmoved since
// the face was added) come from the simulation's bookkeeping of where each face came from.
TEST(SimFalseRemovals, CorrectDeletionsCountZeroAndForcedDeletionsOfUnchangedObjectsAreCounted) {
  const auto db = loadDatabase(kSource / "data");
  {
    // An object is taken away: its faces are deleted, which is right; nothing else is.
    const Scenario s = loadScenario(kSource / "data" / "scenarios" / "removed.json");
    Runner runner(testParams(), db);
    const ScenarioResult dyn = runner.run(s);
    std::size_t deleted = 0, false_removals = 0;
    for (const auto& v : dyn.views) deleted += v.deleted, false_removals += v.false_removals.size();
    EXPECT_GT(deleted, 0u);
    EXPECT_EQ(false_removals, 0u);
    const Comparison c = compare(dyn, runner.runStatic(s), runner.params().change.eta);
    EXPECT_EQ(c.false_removals, 0u);
  }
  {
    // Nothing changes, but a classifier that finds no face at its depth (no depth tolerance, no
    // η-partner) removes everything it sees, and the update deletes exactly R: those are false
    // removals of unchanged objects and of the table, named in the notes.
    const Scenario s = loadScenario(kSource / "data" / "scenarios" / "validated.json");
    RunParams params = testParams();
    params.change.phi.depth_tol_m = 1e-7;
    params.change.phi.depth_tol_per_m2 = 0.0;
    params.change.eta.normal_angle_max_rad = 1e-6;
    params.change.eta.plane_distance_max_m = 1e-7;
    params.update.policy = update::DeletionPolicy::kRemovedOnly;
    Runner runner(params, db);
    const ScenarioResult dyn = runner.run(s);
    std::size_t deleted = 0, false_removals = 0, of_objects = 0;
    for (const auto& v : dyn.views) {
      deleted += v.deleted;
      false_removals += v.false_removals.size();
      EXPECT_TRUE(v.unrecorded_deletions.empty()) << "view " << v.view << ": every deleted face has an origin record";
      for (const auto& f : v.false_removals) of_objects += f.owner != "table" ? 1 : 0;
    }
    EXPECT_GT(false_removals, 0u);
    EXPECT_GT(of_objects, 0u);
    EXPECT_LE(false_removals, deleted);
    Runner plain(testParams(), db);
    const Comparison c = compare(dyn, plain.runStatic(s), plain.params().change.eta);
    EXPECT_EQ(c.false_removals, false_removals);
    std::size_t notes = 0;
    for (const auto& n : c.notes) notes += n.find("false removal in view") != std::string::npos ? 1 : 0;
    EXPECT_EQ(notes, false_removals);
  }
}

// The ground truth attributes a current face from the sensor's truth image, to the owner of
// at least 70 % of its labelled pixels; the facets of one object vote together.
TEST(SimGroundTruth, CurrentFacesBelongToTheOwnerOfSeventyPercentOfTheirPixels) {
  using Kind = FaceOwner::Kind;
  const std::map<brep::FaceId, FaceOwner> owner_of{{0, {Kind::kTable, "", 0, 0}},
                                                   {1001, {Kind::kObject, "a", 0, 1}},
                                                   {1002, {Kind::kObject, "a", 0, 2}},
                                                   {2001, {Kind::kObject, "b", 1, 1}}};
  std::vector<brep::FaceId> labels, truth;
  auto pixels = [&](brep::FaceId current, brep::FaceId scene, int n) {
    for (int i = 0; i < n; ++i) labels.push_back(current), truth.push_back(scene);
  };
  pixels(7, 0, 8), pixels(7, 1001, 2);                         // 80 % table
  pixels(8, 1001, 3), pixels(8, 1002, 3), pixels(8, 2001, 4);  // 60 % a (two facets), 40 % b: mixed
  pixels(9, 2001, 7), pixels(9, 0, 3);                         // exactly 70 % b#1
  pixels(10, 555, 5);                                          // a scene face of no known owner
  pixels(11, brep::kNoFace, 5), pixels(brep::kNoFace, 0, 5);   // unlabelled on either side: no vote
  const auto votes = voteOwners(labels, truth, owner_of);
  ASSERT_EQ(votes.size(), 3u);
  EXPECT_EQ(votes.at(7).owner.kind, Kind::kTable);
  EXPECT_DOUBLE_EQ(votes.at(7).share, 0.8);
  EXPECT_TRUE(votes.at(7).attributed());
  EXPECT_EQ(votes.at(8).owner.object, "a");
  EXPECT_DOUBLE_EQ(votes.at(8).share, 0.6);
  EXPECT_FALSE(votes.at(8).attributed()) << "a face the reconstruction grew across two objects belongs to neither";
  EXPECT_EQ(votes.at(9).owner.object, "b");
  EXPECT_EQ(votes.at(9).owner.version, 1u);
  EXPECT_EQ(votes.at(9).pixels, 10u);
  EXPECT_TRUE(votes.at(9).attributed());
  truth.pop_back();
  EXPECT_TRUE(voteOwners(labels, truth, owner_of).empty()) << "grids of different sizes";
}

// An expectation about a set needs a share of the object's faces in view, not one face.
TEST(SimGroundTruth, ExpectationsNeedHalfOfTheFacesInView) {
  auto only = [](const Expectation& e, const std::map<std::string, OwnerTally>& tally) {
    const auto failures = checkExpectation(e, tally);
    return failures.size() == 1 ? failures.front() : fmt::format("{} failures", failures.size());
  };
  Expectation removed;
  removed.removed = {"a"};
  const OwnerTally one_of_four{.in_view = 4, .in_view_removed = 1, .in_view_occluded = 3, .removed = 1};
  EXPECT_EQ(only(removed, {{"a", one_of_four}}),
            "'a': expected in R, but R holds 1 of its 4 faces in view (V 0, O 3; 50 % needed)");
  OwnerTally two_of_four = one_of_four;
  two_of_four.in_view_removed = 2, two_of_four.in_view_occluded = 2;
  EXPECT_TRUE(checkExpectation(removed, {{"a", two_of_four}}).empty());
  two_of_four.after = 1;
  EXPECT_EQ(only(removed, {{"a", two_of_four}}), "'a': removed, but 1 of its faces are left in the world");
  EXPECT_EQ(checkExpectation(removed, {}).size(), 1u) << "an object the view cannot see is not found removed";

  Expectation validated;
  validated.validated = {"a"};
  const OwnerTally seen{.in_view = 4, .in_view_validated = 3, .in_view_occluded = 1, .removed = 1, .after = 5};
  EXPECT_EQ(only(validated, {{"a", seen}}), "'a': expected validated, but 1 of its faces are in R")
      << "a face in R out of view counts";

  Expectation added;
  added.added = {"b"};
  const OwnerTally explained{.current = 4, .added = 1, .explained = 3, .after = 1};
  EXPECT_EQ(only(added, {{"b", explained}}),
            "'b': expected in A, but A holds 1 of its 4 current faces (explained by W 3, partners of V 0; 50 % needed)")
      << "W cannot have a surface put down this view: explained faces do not count";

  Expectation gone;
  gone.arm_gone = true;
  EXPECT_EQ(only(gone, {{"arm", OwnerTally{.after = 2}}}), "'arm': gone, but 2 of its faces are left in the world");
}

// An object taken away is deleted whole (by its hypothesis)
// once one face is seen through; with the classifier made to see through only one face of four, the
// old rule ("≥ 1 face in R, none left") passed, the share rule fails and says by how much.
TEST(SimGroundTruth, ObjectWithOneFaceOfFourInRIsNotFoundRemoved) {
  Scenario s;
  s.name = "one_face_in_r";
  s.objects = {{"a", "cross", {0.0, 0.1, 0.2}, 0}};
  ViewSpec front;
  front.label = "front";
  front.eye = Eigen::Vector3d(0.0, -0.3, 0.45);
  front.target = Eigen::Vector3d(0.0, 0.15, 0.0);
  ViewSpec left = front;
  left.label = "left";
  left.eye = Eigen::Vector3d(-0.35, -0.3, 0.45);
  ViewSpec removed = front;
  Change take;
  take.op = Change::Op::kRemove;
  take.object = "a";
  removed.changes = {take};
  removed.expect.removed = {"a"};
  s.views = {front, left, removed};
  const auto db = loadDatabase(kSource / "data");

  Runner plain(testParams(), db);
  const ScenarioResult ok = plain.run(s);
  EXPECT_TRUE(ok.passed()) << (ok.views.back().failures.empty() ? "" : ok.views.back().failures.front());

  RunParams params = testParams();
  params.change.phi.seen_through_min = 0.95;  // R only where nearly every pixel is seen through
  Runner strict(params, db);
  const ViewResult v = strict.run(s).views.back();
  ASSERT_TRUE(v.tally.contains("a"));
  const OwnerTally& a = v.tally.at("a");
  ASSERT_GE(a.in_view_removed, 1u) << "setup: the classifier must still see through one face";
  ASSERT_LT(2 * a.in_view_removed, a.in_view) << "setup: fewer than half of a's faces in view must be in R";
  ASSERT_EQ(a.after, 0u) << "setup: the update must still delete a whole";
  ASSERT_EQ(v.failures.size(), 1u);
  EXPECT_EQ(v.failures[0],
            fmt::format("'a': expected in R, but R holds {} of its {} faces in view (V {}, O {}; 50 % needed)",
                        a.in_view_removed, a.in_view, a.in_view_validated, a.in_view_occluded));
}

INSTANTIATE_TEST_SUITE_P(Paper, SimValidation,
                         ::testing::Values("unwanted_signal", "removed", "occluded_then_removed", "added",
                                           "validated"));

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

// Worlds saved by one evaluation and compared by the next (--save-worlds, --against): against itself
// a revision's figures come back unchanged, whichever static world judges; the found counts are
// within the faces of the truth; a folder without the worlds is refused, naming the file.
TEST(SimEvaluation, SavedWorldsComparedWithThemselvesGiveTheSameFigures) {
  const auto db = loadDatabase(kSource / "data");
  Runner runner(testParams(), db);
  const auto scenes = evaluationScenes(kSource / "data", db, 2);
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / fmt::format("facet_worlds_{}", ::getpid());
  std::filesystem::remove_all(dir);
  const EvaluationResult saved = evaluate(runner, scenes, {1}, {}, {dir, {}});
  ASSERT_TRUE(std::filesystem::exists(dir / "eval_2_seed1_dynamic.json"));
  ASSERT_TRUE(std::filesystem::exists(dir / "eval_1_seed1_static.json"));
  const EvaluationResult again = evaluate(runner, scenes, {1}, {}, {{}, dir});
  const Comparison& c = again.total;
  EXPECT_EQ(c.residual, saved.total.residual);
  EXPECT_EQ(c.missing_faces, saved.total.missing_faces);
  EXPECT_GT(c.missing_faces + c.residual, 0u) << "setup: figures that can differ";
  for (const std::size_t v : {c.their_dynamic_residual, c.our_dynamic_residual, c.their_own_residual})
    EXPECT_EQ(v, c.residual);
  for (const std::size_t v : {c.their_dynamic_missing, c.our_dynamic_missing, c.their_own_missing})
    EXPECT_EQ(v, c.missing_faces);
  EXPECT_EQ(c.their_found_dynamic, c.found_dynamic);
  EXPECT_EQ(c.their_found_static, c.found_static);
  EXPECT_GT(c.found_static, c.found_dynamic) << "the static run sees every present object from all six views";
  const std::filesystem::path empty = dir / "none";
  std::filesystem::create_directories(empty);
  try {
    (void)evaluate(runner, scenes, {1}, {}, {{}, empty});
    ADD_FAILURE() << "a folder without the worlds was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("eval_1_seed1_dynamic.json"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

// The whole evaluation guarded, not just its one clean case: five scenes × three seeds per sensor and
// recogniser (the simulated oracle, and facet's own, the tracker's stage), bounded at the values of this
// revision (a regression anywhere fails; tighten them as work improves them). False removals, the
// worst error, and deletions nobody can judge must stay at zero everywhere, and the bookkeeping must
// name an owner for every final face (ghosts are counted from it). With facet's recogniser, its
// precision and recall over every view of the dynamic runs are bounded too.
struct EvaluationBounds {
  const char* sensor_file;
  RecognizerKind recognizer;
  std::size_t residual, ghost, missing;
  double min_precision = 0, min_recall = 0;  ///< facet's recogniser only
};

void PrintTo(const EvaluationBounds& b, std::ostream* os) {
  *os << b.sensor_file << " " << recognizerName(b.recognizer) << " (residual <= " << b.residual
      << ", ghost <= " << b.ghost << ", missing <= " << b.missing << ")";
}

// The bounds every evaluation holds whatever its figures: no failed run, no false removal, no
// deletion without an origin record, every final face owned.
void expectNoFailure(const EvaluationResult& e) {
  EXPECT_EQ(e.errors, 0u);
  EXPECT_EQ(e.total.false_removals, 0u);
  EXPECT_EQ(e.total.unrecorded_deletions, 0u) << "deletions without an origin record: no false removal can be judged";
  EXPECT_EQ(e.total.unexplained_faces, 0u) << "final faces without a single owner by the bookkeeping";
  EXPECT_TRUE(evaluationFailures(e).empty()) << evaluationFailures(e).front();
}

// facet demo's verdict: a failure (failed run, false removal, deletion nobody can judge) fails; figures
// short of the paper's (a residual or ghost faces left) are a goal, not a failure.
TEST(SimEvaluationVerdict, FailuresFailAndFiguresShortOfThePaperAreAGoal) {
  EvaluationResult e;
  EXPECT_EQ(evaluationVerdict(e), EvaluationVerdict::kPass);
  e.total.residual = 4;
  e.total.ghost_faces = 3;
  EXPECT_EQ(evaluationVerdict(e), EvaluationVerdict::kGoal);
  EXPECT_TRUE(evaluationFailures(e).empty());
  EvaluationResult removal = e;
  removal.total.false_removals = 1;
  EXPECT_EQ(evaluationVerdict(removal), EvaluationVerdict::kFail);
  ASSERT_EQ(evaluationFailures(removal).size(), 1u);
  EXPECT_EQ(evaluationFailures(removal).front(), "fixed (facet): 1 false removal");
  EvaluationResult unjudged = e;
  unjudged.total.unrecorded_deletions = 3;
  EXPECT_EQ(evaluationFailures(unjudged),
            std::vector<std::string>{"fixed (facet): 3 deletions without an origin record"});
  EvaluationResult failed = e;
  failed.protocol = "planned";
  failed.errors = 1;
  failed.runs.push_back(SceneEvaluation{.scene = "eval_2", .seed = 4, .error = "update: injected fault"});
  EXPECT_EQ(evaluationFailures(failed),
            std::vector<std::string>{"planned (facet): 1 run failed (first: eval_2 seed 4: update: injected fault)"});
  EXPECT_STREQ(toString(evaluationVerdict(failed)), "FAIL");
}

class SimEvaluationBounds : public ::testing::TestWithParam<EvaluationBounds> {};

TEST_P(SimEvaluationBounds, FiveScenesThreeSeedsStayWithinTodaysFigures) {
#ifdef FACET_SANITIZED
  GTEST_SKIP() << "30 scene runs take about 8 minutes under ASan + UBSan; the ci preset runs this guard";
#endif
  const EvaluationBounds& b = GetParam();
  RunParams params = testParams();
  params.recognizer = b.recognizer;
  params.sensor = loadSimSensorConfig(kSource / "calib" / b.sensor_file);
  const auto db = loadDatabase(kSource / "data");
  Runner runner(params, db);
  const EvaluationResult e = evaluate(runner, evaluationScenes(kSource / "data", db, 5), {1, 2, 3});
  std::printf("%s %s: residual %zu, ghost %zu, missing %zu, false removals %zu, unattributed %zu, errors %zu; %s\n",
              b.sensor_file, std::string(recognizerName(b.recognizer)).c_str(), e.total.residual, e.total.ghost_faces,
              e.total.missing_faces, e.total.false_removals, e.total.unexplained_faces, e.errors,
              describeRecognition(e.recognition).c_str());
  expectNoFailure(e);
  EXPECT_LE(e.total.residual, b.residual);
  EXPECT_LE(e.total.ghost_faces, b.ghost);
  EXPECT_LE(e.total.missing_faces, b.missing);
  if (b.recognizer == RecognizerKind::kFacet) {
    EXPECT_GE(e.recognition.precision(), b.min_precision);
    EXPECT_GE(e.recognition.recall(), b.min_recall);
  }
}

// Measured (release, lavapipe), oracle: n10 22 / 17 / 78, consumer 67 / 41 / 96 before contact and pose error came in (ghosts by the
// ground-truth bookkeeping; by η they were 19 and 61). Two changes moved them, both measured:
// view-to-world registration on exact poses (the consumer camera's noisier planes move its views by
// fractions of a millimetre, a few borderline faces go the other way), and a deletion that no longer
// crosses concave creases, opposed faces or point contacts (update.hpp), which keeps touching
// neighbours and leaves a few arm and ring-facet fragments: then n10 25 / 20 / 79, consumer 73 / 49 / 96.
// The closure finds contacts along holes' borders too (the inner walls of rings and frames
// go with their top): n10 23 / 18 / 79, consumer unchanged; then the companions (D_C, update.hpp: the
// arm's loose pieces go with the arm): n10 14 / 6 / 79, consumer 73 / 46 / 96; then superseded faces
// (change.hpp: a plane across two prism facets is replaced by the facets): n10 11 / 6 / 79, consumer
// unchanged. Facet's recogniser (first bounded here, release, lavapipe): n10 14 / 9 / 79, precision 0.95
// (324/340), recall 0.75 (313/417); consumer 73 / 46 / 96, precision 0.91 (116/128), recall 0.42
// (116/274). Its second round (set selection, deleting by hypotheses two views saw): n10 14 / 9 / 79,
// precision 0.97 (334/344), recall 0.77 (323/417); consumer 78 / 51 / 96, precision 0.93 (118/127),
// recall 0.43 (118/274). Coverage counting the border each reconstructed face lost, and no
// see-through looked up at walls seen beyond 70°: n10 14 / 9 / 79, precision 0.97 (353/363), recall
// 0.82 (342/417); consumer 78 / 51 / 96, precision 0.93 (141/151), recall 0.51 (140/274). Border
// pulls falling with depth and towards corners: n10 14 / 9 / 79, precision 0.98 (356/362), recall
// 0.83 (345/417); consumer 79 / 52 / 96, precision 0.91 (139/153), recall 0.50 (138/274). A placed
// model the view confirms needing only min_coverage_seen: n10 14 / 9 / 79, precision 0.96 (390/407),
// recall 0.89 (373/417); consumer 77 / 50 / 96, precision 0.92 (209/228), recall 0.67 (184/274). A
// scene border far outside its model face pulling with the square of its distance: n10 14 / 9 / 79,
// precision 0.96 (391/407), recall 0.90 (374/417); consumer 76 / 49 / 96, precision 0.92 (210/229),
// recall 0.68 (185/274). A little slack for other compilers' rounding.
INSTANTIATE_TEST_SUITE_P(
    Sensors, SimEvaluationBounds,
    ::testing::Values(EvaluationBounds{"sim_n10.json", RecognizerKind::kOracle, 13, 8, 82},
                      EvaluationBounds{"sim_consumer.json", RecognizerKind::kOracle, 76, 52, 104},
                      EvaluationBounds{"sim_n10.json", RecognizerKind::kFacet, 16, 11, 82, 0.93, 0.86},
                      EvaluationBounds{"sim_consumer.json", RecognizerKind::kFacet, 80, 53, 100, 0.90, 0.63}),
    [](const ::testing::TestParamInfo<EvaluationBounds>& param) {
      const std::string name = param.param.sensor_file;
      return name.substr(4, name.find('.') - 4) + "_" + std::string(recognizerName(param.param.recognizer));
    });

// The explored protocol (facet eval --explore) guarded the same way: five scenes × two seeds, the
// planner's views (budget 8, facet's recogniser) and the random baseline with as many views, each
// bounded at this revision's figures; no failure in either.
TEST(SimExploreBounds, PlannedAndRandomViewsStayWithinTodaysFigures) {
#ifdef FACET_SANITIZED
  GTEST_SKIP() << "40 explored runs take over ten minutes under ASan + UBSan; the ci preset runs this guard";
#endif
  RunParams params = testParams();
  params.recognizer = RecognizerKind::kFacet;
  const auto db = loadDatabase(kSource / "data");
  Runner runner(params, db);
  const auto scenes = evaluationScenes(kSource / "data", db, 5);
  ExploreParams explore;
  explore.budget = 8;
  const EvaluationResult planned = evaluateExplore(runner, scenes, {1, 2}, explore);
  explore.mode = ExploreMode::kRandom;
  const EvaluationResult random = evaluateExplore(runner, scenes, {1, 2}, explore, {}, &planned);
  struct Bound {
    const EvaluationResult* e;
    std::size_t residual, ghost, missing;
    double min_precision, min_recall;
  };
  // Measured (release, lavapipe): planned 7 / 0 / 92, precision 0.97 (424/436), recall 0.94 (350/374);
  // random unchanged, with the planner's repeated pose earning nothing for a face it measured and an
  // unrecognised face weighing like a waiting one (docs/decisions.md, "The planner, tenth step").
  // Before it: planned 8 / 3 / 91, precision 0.97 (420/434), recall 0.93 (360/387);
  // random 15 / 11 / 129, precision 0.93 (371/399), recall 0.90 (304/339), with a kept hypothesis
  // needing no view's confirmation again and one below compete_coverage competing with each view's
  // new candidates. Objects are named sooner, so the planner looks at them less: 5 missing faces
  // more here, and 1.1 per run more over facet eval --explore --seeds 10 (docs/decisions.md,
  // "Recognition, ninth step"). Before it: planned 10 / 6 / 86, precision 0.96 (370/385), recall 0.91 (349/385);
  // random 17 / 13 / 129, precision 0.94 (320/339), recall 0.86 (291/339), with refinement's pull of a
  // border far outside its model face falling with the square of its distance. Before it: planned
  // 9 / 5 / 78, recall 0.90 (344/381); random 16 / 12 / 129. On these ten planned runs the planner then
  // takes other views and misses 8 faces more, while over facet eval --explore --seeds 10 (50 runs,
  // budget 12) residual, ghosts and missing faces all went down (6.5 / 2.2 / 23.8 -> 6.1 / 1.9 / 22.9
  // per run). With a placed model the
  // view confirms needing only min_coverage_seen (before it: planned 13 / 7 / 83, precision 0.97,
  // recall 0.85; random precision 0.96, recall 0.80). With refinement's border
  // pull falling with depth and towards corners (before it: planned 16 / 9 / 87, precision 0.96,
  // recall 0.84; random precision 0.94, recall 0.79). With coverage counting the border each
  // reconstructed face lost (before it: planned 16 / 9 / 86, precision 0.98, recall 0.78;
  // random precision 0.94, recall 0.75). Before the recogniser's
  // second round (issue 35) planned was 12 / 4 / 82, precision 0.97, recall 0.82: the border rules
  // fixed for faces with holes cost 3 residual and 4 ghost faces here (with the old, lenient ones:
  // 8 / 3 / 78), and deleting only by hypotheses two views saw 1 and 1 (docs/decisions.md,
  // "Recognition, second round").
  for (const Bound& b : {Bound{&planned, 8, 1, 93, 0.96, 0.92}, Bound{&random, 16, 12, 133, 0.91, 0.88}}) {
    SCOPED_TRACE(b.e->protocol);
    std::printf("%s: residual %zu, ghost %zu, missing %zu, false removals %zu; %s\n", b.e->protocol.c_str(),
                b.e->total.residual, b.e->total.ghost_faces, b.e->total.missing_faces, b.e->total.false_removals,
                describeRecognition(b.e->recognition).c_str());
    expectNoFailure(*b.e);
    EXPECT_LE(b.e->total.residual, b.residual);
    EXPECT_LE(b.e->total.ghost_faces, b.ghost);
    EXPECT_LE(b.e->total.missing_faces, b.missing);
    EXPECT_GE(b.e->recognition.precision(), b.min_precision);
    EXPECT_GE(b.e->recognition.recall(), b.min_recall);
  }
  // What planning is for: it leaves fewer ghosts than as many random views (measured 0 and 11).
  EXPECT_LT(planned.total.ghost_faces, random.total.ghost_faces);
}

}  // namespace
}  // namespace facet::sim
