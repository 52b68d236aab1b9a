// The view planner's and the candidates' parameters as JSON: every field written, every field read
// and checked.
#include "facet/nbv/params_json.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "core/json_util.hpp"
#include "facet/core/error.hpp"
#include "facet/scene/params_json.hpp"

namespace facet::nbv {
namespace {

constexpr double kMuch = 1e6;  // weights, scores and distances are far below this

ScoreWeights weightsFromJson(const nlohmann::json& j, const std::string& context) {
  json::expectKeys(j, {"waiting", "unrecognised", "predicted", "unseen_table", "stale", "travel_per_rad"}, context);
  ScoreWeights w;
  for (auto [key, field] : {std::pair{"waiting", &w.waiting}, std::pair{"unrecognised", &w.unrecognised},
                            std::pair{"predicted", &w.predicted}, std::pair{"unseen_table", &w.unseen_table},
                            std::pair{"stale", &w.stale}, std::pair{"travel_per_rad", &w.travel_per_rad}}) {
    *field = json::numberIn(j, key, *field, 0, kMuch, false, context);
  }
  return w;
}

}  // namespace

PlannerParams paramsFromJson(const nlohmann::json& j, const std::string& context) {
  json::expectKeys(j,
                   {"scale", "weights", "stop_score", "clearance_m", "eta", "confident_views", "stale_after_views",
                    "min_face_area_m2", "face_inset_m"},
                   context);
  PlannerParams p;
  p.scale = json::numberIn(j, "scale", p.scale, 0, 1, true, context);
  if (auto it = j.find("weights"); it != j.end()) p.weights = weightsFromJson(*it, context + ".weights");
  p.stop_score = json::numberIn(j, "stop_score", p.stop_score, 0, kMuch, false, context);
  p.clearance_m = json::numberIn(j, "clearance_m", p.clearance_m, 0, 10.0, false, context);
  if (auto it = j.find("eta"); it != j.end()) {
    const std::string ctx = context + ".eta";
    p.eta = scene::correspondenceFromJson(*it, ctx, p.eta);
    const scene::CorrespondenceParams& e = p.eta;
    if (!(e.normal_angle_max_rad > 0 && e.normal_angle_max_rad <= std::numbers::pi / 2) ||
        !(e.plane_distance_max_m > 0 && e.plane_distance_max_m <= 10.0) || !(e.overlap_min > 0 && e.overlap_min <= 1)) {
      throw Error(fmt::format("{}: needs an angle in (0, 90] degrees, a plane distance in (0, 10] m and an overlap in "
                              "(0, 1]",
                              ctx),
                  ErrorCode::kInvalidFile);
    }
  }
  if (auto it = j.find("confident_views"); it != j.end())
    p.confident_views = static_cast<int>(json::integer(*it, 1, 1000, context + ".confident_views"));
  if (auto it = j.find("stale_after_views"); it != j.end())
    p.stale_after_views = static_cast<int>(json::integer(*it, 1, 100000, context + ".stale_after_views"));
  p.min_face_area_m2 = json::numberIn(j, "min_face_area_m2", p.min_face_area_m2, 0, 1.0, false, context);
  p.face_inset_m = json::numberIn(j, "face_inset_m", p.face_inset_m, 0, 0.1, false, context);
  return p;
}

nlohmann::json paramsToJson(const PlannerParams& p) {
  const ScoreWeights& w = p.weights;
  return {{"scale", p.scale},
          {"weights",
           {{"waiting", w.waiting},
            {"unrecognised", w.unrecognised},
            {"predicted", w.predicted},
            {"unseen_table", w.unseen_table},
            {"stale", w.stale},
            {"travel_per_rad", w.travel_per_rad}}},
          {"stop_score", p.stop_score},
          {"clearance_m", p.clearance_m},
          {"eta", scene::correspondenceToJson(p.eta)},
          {"confident_views", p.confident_views},
          {"stale_after_views", p.stale_after_views},
          {"min_face_area_m2", p.min_face_area_m2},
          {"face_inset_m", p.face_inset_m}};
}

PlannerParams loadParams(const std::filesystem::path& path) {
  return paramsFromJson(json::readFile(path), path.string());
}

CandidateParams candidateParamsFromJson(const nlohmann::json& j, const std::string& context) {
  json::expectKeys(j,
                   {"count", "height_min_m", "height_max_m", "tilt_min_deg", "tilt_max_deg", "target_grid",
                    "target_margin_m", "seed"},
                   context);
  CandidateParams p;
  if (auto it = j.find("count"); it != j.end())
    p.count = static_cast<int>(json::integer(*it, 1, 100000, context + ".count"));
  p.height_min_m = json::numberIn(j, "height_min_m", p.height_min_m, 0, 10.0, true, context);
  p.height_max_m = json::numberIn(j, "height_max_m", p.height_max_m, p.height_min_m, 10.0, false, context);
  p.tilt_min_deg = json::numberIn(j, "tilt_min_deg", p.tilt_min_deg, 0, 90, false, context);
  p.tilt_max_deg = json::numberIn(j, "tilt_max_deg", p.tilt_max_deg, p.tilt_min_deg, 90, false, context);
  if (auto it = j.find("target_grid"); it != j.end())
    p.target_grid = static_cast<int>(json::integer(*it, 1, 100, context + ".target_grid"));
  p.target_margin_m = json::numberIn(j, "target_margin_m", p.target_margin_m, 0, 10.0, false, context);
  if (auto it = j.find("seed"); it != j.end()) {
    p.seed =
        static_cast<std::uint64_t>(json::integer(*it, 0, std::numeric_limits<std::int64_t>::max(), context + ".seed"));
  }
  return p;
}

nlohmann::json candidateParamsToJson(const CandidateParams& p) {
  return {{"count", p.count},
          {"height_min_m", p.height_min_m},
          {"height_max_m", p.height_max_m},
          {"tilt_min_deg", p.tilt_min_deg},
          {"tilt_max_deg", p.tilt_max_deg},
          {"target_grid", p.target_grid},
          {"target_margin_m", p.target_margin_m},
          {"seed", p.seed}};
}

}  // namespace facet::nbv
