// The recogniser's parameters as JSON: every field written, every field read and checked.
#include "facet/recog/params_json.hpp"

#include <fmt/format.h>

#include <cmath>
#include <numbers>

#include "core/json_util.hpp"
#include "facet/core/error.hpp"

namespace facet::recog {
namespace {

constexpr const char* kKeys[] = {"normal_angle_max_rad",
                                 "plane_distance_max_m",
                                 "neighbour_gap_m",
                                 "min_pair_angle_rad",
                                 "min_coverage",
                                 "min_coverage_seen",
                                 "compete_coverage",
                                 "max_rms_m",
                                 "min_faces",
                                 "min_face_area_m2",
                                 "max_outside",
                                 "boundary_inset_m",
                                 "border_reach_m",
                                 "inside_tol_m",
                                 "max_violation",
                                 "table_tol_m",
                                 "see_through_tol_m",
                                 "max_see_through",
                                 "see_through_incidence_max_rad",
                                 "hypothesis_cost_m2",
                                 "max_candidates",
                                 "confirm_views",
                                 "use_table"};

}  // namespace

RecognizerParams paramsFromJson(const nlohmann::json& j, const std::string& context) {
  json::expectKeys(j, kKeys, context);
  constexpr double kRightAngle = std::numbers::pi / 2;
  constexpr double kFar = 10.0;  // metres: longer than any tolerance of a table-top scene
  RecognizerParams p;
  p.normal_angle_max_rad =
      json::numberIn(j, "normal_angle_max_rad", p.normal_angle_max_rad, 0, kRightAngle, true, context);
  p.plane_distance_max_m = json::numberIn(j, "plane_distance_max_m", p.plane_distance_max_m, 0, kFar, true, context);
  p.neighbour_gap_m = json::numberIn(j, "neighbour_gap_m", p.neighbour_gap_m, 0, kFar, false, context);
  p.min_pair_angle_rad = json::numberIn(j, "min_pair_angle_rad", p.min_pair_angle_rad, 0, kRightAngle, false, context);
  p.min_coverage = json::numberIn(j, "min_coverage", p.min_coverage, 0, 1, false, context);
  p.min_coverage_seen = json::numberIn(j, "min_coverage_seen", p.min_coverage_seen, 0, 1, false, context);
  p.compete_coverage = json::numberIn(j, "compete_coverage", p.compete_coverage, 0, 1, false, context);
  p.max_rms_m = json::numberIn(j, "max_rms_m", p.max_rms_m, 0, kFar, true, context);
  if (auto it = j.find("min_faces"); it != j.end())
    p.min_faces = static_cast<int>(json::integer(*it, 1, 1000, context + ".min_faces"));
  p.min_face_area_m2 = json::numberIn(j, "min_face_area_m2", p.min_face_area_m2, 0, kFar, false, context);
  p.max_outside = json::numberIn(j, "max_outside", p.max_outside, 0, 1, false, context);
  p.boundary_inset_m = json::numberIn(j, "boundary_inset_m", p.boundary_inset_m, 0, kFar, false, context);
  p.border_reach_m = json::numberIn(j, "border_reach_m", p.border_reach_m, 0, kFar, false, context);
  p.inside_tol_m = json::numberIn(j, "inside_tol_m", p.inside_tol_m, 0, kFar, false, context);
  p.max_violation = json::numberIn(j, "max_violation", p.max_violation, 0, 1, false, context);
  p.table_tol_m = json::numberIn(j, "table_tol_m", p.table_tol_m, 0, kFar, false, context);
  p.see_through_tol_m = json::numberIn(j, "see_through_tol_m", p.see_through_tol_m, 0, kFar, false, context);
  p.max_see_through = json::numberIn(j, "max_see_through", p.max_see_through, 0, 1, false, context);
  p.see_through_incidence_max_rad = json::numberIn(j, "see_through_incidence_max_rad", p.see_through_incidence_max_rad,
                                                   0, kRightAngle, true, context);
  p.hypothesis_cost_m2 = json::numberIn(j, "hypothesis_cost_m2", p.hypothesis_cost_m2, 0, 1, false, context);
  if (auto it = j.find("max_candidates"); it != j.end())
    p.max_candidates = static_cast<int>(json::integer(*it, 1, 10'000'000, context + ".max_candidates"));
  if (auto it = j.find("confirm_views"); it != j.end())
    p.confirm_views = static_cast<int>(json::integer(*it, 1, 1000, context + ".confirm_views"));
  p.use_table = json::booleanOr(j, "use_table", p.use_table, context);
  return p;
}

nlohmann::json paramsToJson(const RecognizerParams& p) {
  return {{"normal_angle_max_rad", p.normal_angle_max_rad},
          {"plane_distance_max_m", p.plane_distance_max_m},
          {"neighbour_gap_m", p.neighbour_gap_m},
          {"min_pair_angle_rad", p.min_pair_angle_rad},
          {"min_coverage", p.min_coverage},
          {"min_coverage_seen", p.min_coverage_seen},
          {"compete_coverage", p.compete_coverage},
          {"max_rms_m", p.max_rms_m},
          {"min_faces", p.min_faces},
          {"min_face_area_m2", p.min_face_area_m2},
          {"max_outside", p.max_outside},
          {"boundary_inset_m", p.boundary_inset_m},
          {"border_reach_m", p.border_reach_m},
          {"inside_tol_m", p.inside_tol_m},
          {"max_violation", p.max_violation},
          {"table_tol_m", p.table_tol_m},
          {"see_through_tol_m", p.see_through_tol_m},
          {"max_see_through", p.max_see_through},
          {"see_through_incidence_max_rad", p.see_through_incidence_max_rad},
          {"hypothesis_cost_m2", p.hypothesis_cost_m2},
          {"max_candidates", p.max_candidates},
          {"confirm_views", p.confirm_views},
          {"use_table", p.use_table}};
}

RecognizerParams loadParams(const std::filesystem::path& path) {
  return paramsFromJson(json::readFile(path), path.string());
}

}  // namespace facet::recog
