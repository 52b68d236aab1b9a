// The parameter files: UpdateParams' and ReconstructParams' JSON (every field round-trips, unknown
// keys and bad values are named), and TrackerConfig::fromFile, which reads each module's part with
// that module's own reader.
#include <gtest/gtest.h>

#include <cstddef>
#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "facet/core/error.hpp"
#include "facet/change/params_json.hpp"
#include "facet/recon/params_json.hpp"
#include "facet/tracker/tracker.hpp"
#include "facet/update/params_json.hpp"
#include "params_test_util.hpp"
#include "test_util.hpp"

namespace facet {
namespace {

using facet::testing::leaves;
using facet::testing::refusal;

update::UpdateParams nonDefaultUpdateParams() {
  update::UpdateParams p;
  p.policy = update::DeletionPolicy::kRings;
  p.rings = 2;
  p.aging_views = 5;
  p.aging_seconds = 1.5;
  p.closure_gap_m = 0.01;
  p.companion_reach_m = 0.05;
  p.snap_tol_m = 0.003;
  p.validate = false;
  return p;
}

TEST(UpdateParamsJson, EveryFieldRoundTrips) {
  const update::UpdateParams fresh, set = nonDefaultUpdateParams();
  const std::string text = update::paramsToJson(set).dump(2);
  const update::UpdateParams back = update::paramsFromJson(nlohmann::json::parse(text), "update parameters");
  std::size_t checked = 0;
  FACET_EXPECT_ROUND_TRIP(policy);
  FACET_EXPECT_ROUND_TRIP(rings);
  FACET_EXPECT_ROUND_TRIP(aging_views);
  FACET_EXPECT_ROUND_TRIP(aging_seconds);
  FACET_EXPECT_ROUND_TRIP(closure_gap_m);
  FACET_EXPECT_ROUND_TRIP(companion_reach_m);
  FACET_EXPECT_ROUND_TRIP(snap_tol_m);
  FACET_EXPECT_ROUND_TRIP(validate);
  EXPECT_EQ(checked, leaves(nlohmann::json::parse(text))) << "the writer writes a field this test does not check";
}

TEST(UpdateParamsJson, UnknownKeysAndBadValuesAreNamed) {
  auto read = [](const char* text) {
    return refusal([&] { (void)update::paramsFromJson(nlohmann::json::parse(text), "update parameters"); });
  };
  EXPECT_NE(read(R"({"ring": 2})").find("unknown key 'ring'"), std::string::npos);
  EXPECT_NE(read(R"({"rings": -1})").find("rings"), std::string::npos);
  EXPECT_NE(read(R"({"policy": "sometimes"})").find("policy"), std::string::npos);
  EXPECT_NE(read(R"({"closure_gap_m": -0.1})").find("closure_gap_m"), std::string::npos);
  EXPECT_NE(read(R"({"companion_reach_m": -0.1})").find("companion_reach_m"), std::string::npos);
  EXPECT_NE(read(R"({"snap_tol_m": 1e-12})").find("snap_tol_m"), std::string::npos);
  EXPECT_NE(read(R"({"validate": 1})").find("validate"), std::string::npos);
}

recon::ReconstructParams nonDefaultReconstructParams() {
  recon::ReconstructParams p;
  auto& s = p.segmentation;
  s.cell_size_px = 10;
  s.cell_valid_fraction = 0.7;
  s.sigma_min_m = 0.001;
  s.sigma_k_per_m = 0.002;
  s.cell_rms_max_sigma = 2.5;
  s.grow_angle_max_rad = 0.2;
  s.grow_dist_max_sigma = 4.5;
  s.min_region_cells = 4;
  s.merge_angle_max_rad = 0.15;
  s.merge_rms_max_sigma = 2.25;
  s.merge_angle_sigma_k = 2.5;
  s.merge_angle_cap_rad = 0.3;
  s.merge_gap_cells = 3;
  s.pixel_dist_max_sigma = 3.5;
  s.min_segment_px = 250;
  s.strip_max_px = 2500;
  s.strip_border_fraction = 0.35;
  s.gap_fill_px = 6;
  s.gap_fill_dist_max_sigma = 7.5;
  s.bridge_gap_px = 3;
  auto& f = p.faces;
  f.simplify_tol_m = 0.002;
  f.simplify_tol_per_m = 0.005;
  f.crease_angle_min_rad = 0.2;
  f.crease_gap_m = 0.015;
  f.crease_gap_per_m2 = 0.02;
  f.crease_fraction_min = 0.75;
  f.corner_dist_max_m = 0.025;
  f.min_area_m2 = 0.001;
  f.min_hole_area_m2 = 0.0003;
  f.max_incidence_rad = 1.2;
  f.snap_tol_m = 2e-8;
  p.limits.depth_min_m = 0.1;
  p.limits.depth_max_m = 5.0;
  p.validate = false;
  return p;
}

TEST(ReconstructParamsJson, EveryFieldRoundTrips) {
  const recon::ReconstructParams fresh, set = nonDefaultReconstructParams();
  const std::string text = recon::paramsToJson(set).dump(2);
  const recon::ReconstructParams back = recon::paramsFromJson(nlohmann::json::parse(text), "reconstruction parameters");
  std::size_t checked = 0;
  FACET_EXPECT_ROUND_TRIP(segmentation.cell_size_px);
  FACET_EXPECT_ROUND_TRIP(segmentation.cell_valid_fraction);
  FACET_EXPECT_ROUND_TRIP(segmentation.sigma_min_m);
  FACET_EXPECT_ROUND_TRIP(segmentation.sigma_k_per_m);
  FACET_EXPECT_ROUND_TRIP(segmentation.cell_rms_max_sigma);
  FACET_EXPECT_ROUND_TRIP(segmentation.grow_angle_max_rad);
  FACET_EXPECT_ROUND_TRIP(segmentation.grow_dist_max_sigma);
  FACET_EXPECT_ROUND_TRIP(segmentation.min_region_cells);
  FACET_EXPECT_ROUND_TRIP(segmentation.merge_angle_max_rad);
  FACET_EXPECT_ROUND_TRIP(segmentation.merge_rms_max_sigma);
  FACET_EXPECT_ROUND_TRIP(segmentation.merge_angle_sigma_k);
  FACET_EXPECT_ROUND_TRIP(segmentation.merge_angle_cap_rad);
  FACET_EXPECT_ROUND_TRIP(segmentation.merge_gap_cells);
  FACET_EXPECT_ROUND_TRIP(segmentation.pixel_dist_max_sigma);
  FACET_EXPECT_ROUND_TRIP(segmentation.min_segment_px);
  FACET_EXPECT_ROUND_TRIP(segmentation.strip_max_px);
  FACET_EXPECT_ROUND_TRIP(segmentation.strip_border_fraction);
  FACET_EXPECT_ROUND_TRIP(segmentation.gap_fill_px);
  FACET_EXPECT_ROUND_TRIP(segmentation.gap_fill_dist_max_sigma);
  FACET_EXPECT_ROUND_TRIP(segmentation.bridge_gap_px);
  FACET_EXPECT_ROUND_TRIP(faces.simplify_tol_m);
  FACET_EXPECT_ROUND_TRIP(faces.simplify_tol_per_m);
  FACET_EXPECT_ROUND_TRIP(faces.crease_angle_min_rad);
  FACET_EXPECT_ROUND_TRIP(faces.crease_gap_m);
  FACET_EXPECT_ROUND_TRIP(faces.crease_gap_per_m2);
  FACET_EXPECT_ROUND_TRIP(faces.crease_fraction_min);
  FACET_EXPECT_ROUND_TRIP(faces.corner_dist_max_m);
  FACET_EXPECT_ROUND_TRIP(faces.min_area_m2);
  FACET_EXPECT_ROUND_TRIP(faces.min_hole_area_m2);
  FACET_EXPECT_ROUND_TRIP(faces.max_incidence_rad);
  FACET_EXPECT_ROUND_TRIP(faces.snap_tol_m);
  FACET_EXPECT_ROUND_TRIP(limits.depth_min_m);
  FACET_EXPECT_ROUND_TRIP(limits.depth_max_m);
  FACET_EXPECT_ROUND_TRIP(validate);
  EXPECT_EQ(checked, leaves(nlohmann::json::parse(text))) << "the writer writes a field this test does not check";
}

TEST(ReconstructParamsJson, UnknownKeysAndBadValuesAreNamed) {
  auto read = [](const char* text) {
    return refusal([&] { (void)recon::paramsFromJson(nlohmann::json::parse(text), "reconstruction parameters"); });
  };
  EXPECT_NE(read(R"({"segmentation": {"cell_size": 8}})").find("unknown key 'cell_size'"), std::string::npos);
  EXPECT_NE(read(R"({"segmentation": {"cell_size_px": 1}})").find("segmentation.cell_size_px"), std::string::npos);
  EXPECT_NE(read(R"({"faces": {"crease_fraction_min": 2}})").find("faces.crease_fraction_min must be a fraction"),
            std::string::npos);
  EXPECT_NE(read(R"({"faces": {"snap_tol_m": 0}})").find("faces.snap_tol_m"), std::string::npos);
  EXPECT_NE(read(R"({"faces": {"min_area_m2": "small"}})").find("faces: 'min_area_m2' must be a number"),
            std::string::npos);
  EXPECT_NE(read(R"({"limits": {"depth_min_m": 30}})").find("depth_max_m"), std::string::npos);
  EXPECT_NE(read(R"({"validate": "yes"})").find("validate"), std::string::npos);
}

// TrackerConfig::fromFile composes the modules' readers: what their writers give reads back whole.
TEST(TrackerConfigFile, ReadsEachModuleByItsOwnReader) {
  const auto dir = std::filesystem::temp_directory_path() / fmt::format("facet_config_{}", ::getpid());
  std::filesystem::create_directories(dir);
  change::ChangeParams change;
  change.phi.seen_pixels_min = 12;
  change.eta.overlap_min = 0.6;
  const update::UpdateParams update = nonDefaultUpdateParams();
  const recon::ReconstructParams reconstruction = nonDefaultReconstructParams();
  nlohmann::json j = {{"change", nlohmann::json::parse(change::paramsToJson(change).dump(2))},
                      {"update", nlohmann::json::parse(update::paramsToJson(update).dump(2))},
                      {"reconstruction", nlohmann::json::parse(recon::paramsToJson(reconstruction).dump(2))},
                      {"working_surface", {{"size_m", {1.2, 0.8}}}},
                      {"cpu_projector", true},
                      {"cpu_fallback", true}};
  std::ofstream(dir / "tracker.json") << j.dump(1);
  const TrackerConfig c = TrackerConfig::fromFile(dir / "tracker.json");
  EXPECT_EQ(change::paramsToJson(c.change).dump(2), change::paramsToJson(change).dump(2));
  EXPECT_EQ(update::paramsToJson(c.update).dump(2), update::paramsToJson(update).dump(2));
  EXPECT_EQ(recon::paramsToJson(c.reconstruction).dump(2), recon::paramsToJson(reconstruction).dump(2));
  ASSERT_TRUE(c.working_surface.has_value());
  EXPECT_EQ(c.projector.backend, gpu::Backend::kCpu);
  EXPECT_TRUE(c.projector.cpu_fallback);
  auto refused = [&](const nlohmann::json& doc) {
    std::ofstream(dir / "bad.json", std::ios::trunc) << doc.dump();
    return refusal([&] { (void)TrackerConfig::fromFile(dir / "bad.json"); });
  };
  EXPECT_NE(refused({{"projektor", {}}}).find("unknown key 'projektor'"), std::string::npos);
  EXPECT_NE(refused({{"update", {{"snap_tol", 0.002}}}}).find("update: unknown key 'snap_tol'"), std::string::npos);
  EXPECT_NE(refused({{"reconstruction", {{"faces", {{"min_area", 1}}}}}}).find("unknown key 'min_area'"),
            std::string::npos);
  EXPECT_NE(refused({{"working_surface", {{"size_m", {1, 1}}, {"T_table", 1}}}}).find("unknown key 'T_table'"),
            std::string::npos);
  std::filesystem::remove_all(dir);
}
#undef FACET_EXPECT_ROUND_TRIP

}  // namespace
}  // namespace facet
