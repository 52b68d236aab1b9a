#pragma once
/// @file
/// The view planner's parameters to and from JSON, the way every module's parameters are read and
/// written (`paramsFromJson`, `paramsToJson`, `loadParams`; the candidates' parameters beside them).

#include <facet/nbv/planner.hpp>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace facet::nbv {

/// {"scale", "weights": {"waiting", "unrecognised", "predicted", "unseen_table", "stale", "travel_per_rad"},
///  "stop_score", "clearance_m", "eta": {...}, "confident_views", "stale_after_views"}, any field
/// optional. Throws facet::Error (kInvalidFile) naming `context` and the field on an unknown key, a
/// mistyped value or a value out of range (scale in (0, 1], weights and distances not negative).
PlannerParams paramsFromJson(const nlohmann::json& j, const std::string& context);
/// Every field; paramsFromJson(paramsToJson(p)) gives p back (η's angle to rounding, via degrees).
nlohmann::json paramsToJson(const PlannerParams& params);
/// paramsFromJson of a file (kInvalidFile naming it when it cannot be read or parsed).
PlannerParams loadParams(const std::filesystem::path& path);

/// {"count", "height_min_m", "height_max_m", "tilt_min_deg", "tilt_max_deg", "target_grid",
///  "target_margin_m", "seed"}, any field optional; refusals as paramsFromJson (bands ordered, tilts
/// in [0, 90]°, counts at least 1).
CandidateParams candidateParamsFromJson(const nlohmann::json& j, const std::string& context);
nlohmann::json candidateParamsToJson(const CandidateParams& params);

}  // namespace facet::nbv
