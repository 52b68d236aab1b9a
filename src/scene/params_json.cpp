// η's parameters as JSON (the change parameters' "eta", the planner's "eta").
#include "facet/scene/params_json.hpp"

#include <numbers>

#include "core/json_util.hpp"

namespace facet::scene {
namespace {
constexpr double kDegPerRad = 180.0 / std::numbers::pi;
}  // namespace

CorrespondenceParams correspondenceFromJson(const nlohmann::json& j, const std::string& context,
                                            CorrespondenceParams base) {
  json::expectKeys(j, {"normal_angle_max_deg", "plane_distance_max_m", "overlap_min"}, context);
  base.normal_angle_max_rad =
      json::numberOr(j, "normal_angle_max_deg", base.normal_angle_max_rad * kDegPerRad, context) / kDegPerRad;
  base.plane_distance_max_m = json::numberOr(j, "plane_distance_max_m", base.plane_distance_max_m, context);
  base.overlap_min = json::numberOr(j, "overlap_min", base.overlap_min, context);
  return base;
}

nlohmann::json correspondenceToJson(const CorrespondenceParams& eta) {
  return {{"normal_angle_max_deg", eta.normal_angle_max_rad * kDegPerRad},
          {"plane_distance_max_m", eta.plane_distance_max_m},
          {"overlap_min", eta.overlap_min}};
}

}  // namespace facet::scene
