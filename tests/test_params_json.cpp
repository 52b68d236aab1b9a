// The recogniser's and the view planner's parameters as JSON, read and written the way every
// module's are: every field round-trips, unknown keys and bad values are refused naming the field,
// and the tracker's configuration file sets the recogniser's.
#include <gtest/gtest.h>

#include <cstddef>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "facet/core/error.hpp"
#include "facet/nbv/params_json.hpp"
#include "facet/recog/params_json.hpp"
#include "facet/tracker/tracker.hpp"
#include "params_test_util.hpp"
#include "test_util.hpp"

namespace facet {
namespace {

using facet::testing::leaves;
using facet::testing::refusal;

recog::RecognizerParams nonDefaultRecognizerParams() {
  recog::RecognizerParams p;
  p.normal_angle_max_rad = 0.12;
  p.plane_distance_max_m = 0.006;
  p.neighbour_gap_m = 0.03;
  p.min_pair_angle_rad = 0.5;
  p.min_coverage = 0.3;
  p.min_coverage_seen = 0.15;
  p.compete_coverage = 0.35;
  p.max_rms_m = 0.004;
  p.min_faces = 3;
  p.min_face_area_m2 = 5e-4;
  p.max_outside = 0.25;
  p.boundary_inset_m = 0.004;
  p.border_reach_m = 0.015;
  p.inside_tol_m = 0.012;
  p.max_violation = 0.06;
  p.table_tol_m = 0.015;
  p.see_through_tol_m = 0.025;
  p.max_see_through = 0.05;
  p.see_through_incidence_max_rad = 1.0;
  p.hypothesis_cost_m2 = 0.003;
  p.confirm_views = 3;
  p.max_candidates = 5000;
  p.use_table = false;
  return p;
}

TEST(RecognizerParamsJson, EveryFieldRoundTrips) {
  const recog::RecognizerParams fresh, set = nonDefaultRecognizerParams();
  const nlohmann::json j = recog::paramsToJson(set);
  const recog::RecognizerParams back = recog::paramsFromJson(nlohmann::json::parse(j.dump()), "recognizer");
  std::size_t checked = 0;
  FACET_EXPECT_ROUND_TRIP(normal_angle_max_rad);
  FACET_EXPECT_ROUND_TRIP(plane_distance_max_m);
  FACET_EXPECT_ROUND_TRIP(neighbour_gap_m);
  FACET_EXPECT_ROUND_TRIP(min_pair_angle_rad);
  FACET_EXPECT_ROUND_TRIP(min_coverage);
  FACET_EXPECT_ROUND_TRIP(min_coverage_seen);
  FACET_EXPECT_ROUND_TRIP(compete_coverage);
  FACET_EXPECT_ROUND_TRIP(max_rms_m);
  FACET_EXPECT_ROUND_TRIP(min_faces);
  FACET_EXPECT_ROUND_TRIP(min_face_area_m2);
  FACET_EXPECT_ROUND_TRIP(max_outside);
  FACET_EXPECT_ROUND_TRIP(boundary_inset_m);
  FACET_EXPECT_ROUND_TRIP(border_reach_m);
  FACET_EXPECT_ROUND_TRIP(inside_tol_m);
  FACET_EXPECT_ROUND_TRIP(max_violation);
  FACET_EXPECT_ROUND_TRIP(table_tol_m);
  FACET_EXPECT_ROUND_TRIP(see_through_tol_m);
  FACET_EXPECT_ROUND_TRIP(max_see_through);
  FACET_EXPECT_ROUND_TRIP(see_through_incidence_max_rad);
  FACET_EXPECT_ROUND_TRIP(hypothesis_cost_m2);
  FACET_EXPECT_ROUND_TRIP(confirm_views);
  FACET_EXPECT_ROUND_TRIP(max_candidates);
  FACET_EXPECT_ROUND_TRIP(use_table);
  EXPECT_EQ(checked, leaves(j)) << "the writer writes a field this test does not check";
  // The defaults are accepted as written.
  EXPECT_NO_THROW((void)recog::paramsFromJson(recog::paramsToJson({}), "defaults"));
}

TEST(RecognizerParamsJson, UnknownKeysAndBadValuesAreNamed) {
  auto read = [](const char* text) {
    return refusal([&] { (void)recog::paramsFromJson(nlohmann::json::parse(text), "recognizer"); });
  };
  EXPECT_NE(read(R"({"min_coverage_share": 0.3})").find("unknown key 'min_coverage_share'"), std::string::npos);
  EXPECT_NE(read(R"({"normal_angle_max_rad": 2.0})").find("'normal_angle_max_rad' is 2"), std::string::npos);
  EXPECT_NE(read(R"({"normal_angle_max_rad": 0})").find("normal_angle_max_rad"), std::string::npos);
  EXPECT_NE(read(R"({"min_coverage": 1.5})").find("min_coverage"), std::string::npos);
  EXPECT_NE(read(R"({"max_rms_m": -0.001})").find("max_rms_m"), std::string::npos);
  EXPECT_NE(read(R"({"min_faces": 0})").find("min_faces"), std::string::npos);
  EXPECT_NE(read(R"({"max_candidates": 1.5})").find("max_candidates"), std::string::npos);
  EXPECT_NE(read(R"({"use_table": "yes"})").find("use_table"), std::string::npos);
  EXPECT_NE(read(R"({"inside_tol_m": "1 cm"})").find("inside_tol_m"), std::string::npos);
  EXPECT_NE(read(R"([1, 2])").find("recognizer"), std::string::npos);
}

nbv::PlannerParams nonDefaultPlannerParams() {
  nbv::PlannerParams p;
  p.scale = 0.5;
  p.weights.waiting = 2.0;
  p.weights.unrecognised = 0.75;
  p.weights.predicted = 1.5;
  p.weights.unseen_table = 0.01;
  p.weights.stale = 0.25;
  p.weights.travel_per_rad = 0.1;
  p.stop_score = 1.0;
  p.clearance_m = 0.12;
  p.eta.normal_angle_max_rad = 0.1;
  p.eta.plane_distance_max_m = 0.02;
  p.eta.overlap_min = 0.6;
  p.confident_views = 3;
  p.stale_after_views = 4;
  p.min_face_area_m2 = 0.001;
  p.face_inset_m = 0.004;
  return p;
}

TEST(PlannerParamsJson, EveryFieldRoundTrips) {
  const nbv::PlannerParams fresh, set = nonDefaultPlannerParams();
  const nlohmann::json j = nbv::paramsToJson(set);
  const nbv::PlannerParams back = nbv::paramsFromJson(nlohmann::json::parse(j.dump()), "planner");
  std::size_t checked = 0;
  FACET_EXPECT_ROUND_TRIP(scale);
  FACET_EXPECT_ROUND_TRIP(weights.waiting);
  FACET_EXPECT_ROUND_TRIP(weights.unrecognised);
  FACET_EXPECT_ROUND_TRIP(weights.predicted);
  FACET_EXPECT_ROUND_TRIP(weights.unseen_table);
  FACET_EXPECT_ROUND_TRIP(weights.stale);
  FACET_EXPECT_ROUND_TRIP(weights.travel_per_rad);
  FACET_EXPECT_ROUND_TRIP(stop_score);
  FACET_EXPECT_ROUND_TRIP(clearance_m);
  FACET_EXPECT_ROUND_TRIP(eta.normal_angle_max_rad);
  FACET_EXPECT_ROUND_TRIP(eta.plane_distance_max_m);
  FACET_EXPECT_ROUND_TRIP(eta.overlap_min);
  FACET_EXPECT_ROUND_TRIP(confident_views);
  FACET_EXPECT_ROUND_TRIP(stale_after_views);
  FACET_EXPECT_ROUND_TRIP(min_face_area_m2);
  FACET_EXPECT_ROUND_TRIP(face_inset_m);
  EXPECT_EQ(checked, leaves(j)) << "the writer writes a field this test does not check";
  EXPECT_NO_THROW((void)nbv::paramsFromJson(nbv::paramsToJson({}), "defaults"));
}

TEST(PlannerParamsJson, UnknownKeysAndBadValuesAreNamed) {
  auto read = [](const char* text) {
    return refusal([&] { (void)nbv::paramsFromJson(nlohmann::json::parse(text), "planner"); });
  };
  EXPECT_NE(read(R"({"stop": 1})").find("unknown key 'stop'"), std::string::npos);
  EXPECT_NE(read(R"({"scale": 0})").find("'scale' is 0"), std::string::npos);
  EXPECT_NE(read(R"({"scale": 2})").find("scale"), std::string::npos);
  EXPECT_NE(read(R"({"weights": {"waiting": -1}})").find("planner.weights: 'waiting'"), std::string::npos);
  EXPECT_NE(read(R"({"weights": {"wait": 1}})").find("unknown key 'wait'"), std::string::npos);
  EXPECT_NE(read(R"({"clearance_m": -0.1})").find("clearance_m"), std::string::npos);
  EXPECT_NE(read(R"({"eta": {"overlap_min": 0}})").find("planner.eta"), std::string::npos);
  EXPECT_NE(read(R"({"eta": {"normal_angle_max_rad": 0.1}})").find("unknown key 'normal_angle_max_rad'"),
            std::string::npos);
  EXPECT_NE(read(R"({"confident_views": 0})").find("confident_views"), std::string::npos);
}

TEST(CandidateParamsJson, EveryFieldRoundTripsAndBadValuesAreNamed) {
  nbv::CandidateParams set;
  set.count = 32;
  set.height_min_m = 0.5;
  set.height_max_m = 0.9;
  set.tilt_min_deg = 15;
  set.tilt_max_deg = 50;
  set.target_grid = 4;
  set.target_margin_m = 0.1;
  set.seed = 7;
  const nbv::CandidateParams fresh;
  const nlohmann::json j = nbv::candidateParamsToJson(set);
  const nbv::CandidateParams back = nbv::candidateParamsFromJson(nlohmann::json::parse(j.dump()), "candidates");
  std::size_t checked = 0;
  FACET_EXPECT_ROUND_TRIP(count);
  FACET_EXPECT_ROUND_TRIP(height_min_m);
  FACET_EXPECT_ROUND_TRIP(height_max_m);
  FACET_EXPECT_ROUND_TRIP(tilt_min_deg);
  FACET_EXPECT_ROUND_TRIP(tilt_max_deg);
  FACET_EXPECT_ROUND_TRIP(target_grid);
  FACET_EXPECT_ROUND_TRIP(target_margin_m);
  FACET_EXPECT_ROUND_TRIP(seed);
  EXPECT_EQ(checked, leaves(j)) << "the writer writes a field this test does not check";
  auto read = [](const char* text) {
    return refusal([&] { (void)nbv::candidateParamsFromJson(nlohmann::json::parse(text), "candidates"); });
  };
  EXPECT_NE(read(R"({"height_min_m": 0.9, "height_max_m": 0.5})").find("height_max_m"), std::string::npos);
  EXPECT_NE(read(R"({"tilt_max_deg": 95})").find("tilt_max_deg"), std::string::npos);
  EXPECT_NE(read(R"({"count": 0})").find("count"), std::string::npos);
  EXPECT_NE(read(R"({"tilt": 20})").find("unknown key 'tilt'"), std::string::npos);
}

// The tracker's configuration file sets the recogniser's parameters, refuses bad ones naming the
// file and the field, and a tracker state records them (a state saved with others is refused).
TEST(TrackerConfigFile, SetsTheRecognizersParameters) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "facet_params_json";
  std::filesystem::create_directories(dir);
  const std::filesystem::path path = dir / "tracker.json";
  const recog::RecognizerParams set = nonDefaultRecognizerParams();
  std::ofstream(path) << nlohmann::json{{"recognize", true}, {"recognizer", recog::paramsToJson(set)}}.dump(2);
  const TrackerConfig c = TrackerConfig::fromFile(path);
  EXPECT_TRUE(c.recognize);
  EXPECT_EQ(recog::paramsToJson(c.recognizer), recog::paramsToJson(set));
  std::ofstream(path) << R"({"recognizer": {"min_coverage": 2}})";
  const std::string why = refusal([&] { (void)TrackerConfig::fromFile(path); });
  EXPECT_NE(why.find("tracker.json: recognizer: 'min_coverage' is 2"), std::string::npos) << why;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace facet
