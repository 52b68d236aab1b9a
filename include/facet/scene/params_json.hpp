#pragma once
/// @file
/// η's parameters to and from JSON, for every module whose parameters hold them (change, nbv). The
/// angle is written in degrees ("normal_angle_max_deg"), as the change parameters always were.

#include <facet/scene/correspondence.hpp>

#include <nlohmann/json.hpp>

#include <string>

namespace facet::scene {

/// {"normal_angle_max_deg", "plane_distance_max_m", "overlap_min"}, any field optional, over `base`.
/// Throws facet::Error (kInvalidFile) naming `context` and the field on an unknown key or a mistyped
/// value (the ranges are the caller's to check).
CorrespondenceParams correspondenceFromJson(const nlohmann::json& j, const std::string& context,
                                            CorrespondenceParams base = {});
nlohmann::json correspondenceToJson(const CorrespondenceParams& eta);

}  // namespace facet::scene
