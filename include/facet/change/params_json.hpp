#pragma once
/// @file
/// The change parameters (η, ϕ) to and from JSON, the way every module's parameters are read and written
/// (change, update, recon, registration, recog, nbv: `paramsFromJson`, `paramsToJson`, `loadParams`).

#include <facet/change/change.hpp>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace facet::change {

/// {"eta": {"normal_angle_max_deg", "plane_distance_max_m", "overlap_min"}, "phi": {...}}, any field
/// optional. Throws facet::Error (kInvalidFile) naming `context` and the field on an unknown key, a
/// mistyped value or a value out of range.
ChangeParams paramsFromJson(const nlohmann::json& j, const std::string& context);
/// Every field (η's angle in degrees); paramsFromJson(paramsToJson(p)) gives p back (the angle to rounding).
nlohmann::json paramsToJson(const ChangeParams& params);
/// paramsFromJson of a file (kInvalidFile naming it when it cannot be read or parsed).
ChangeParams loadParams(const std::filesystem::path& path);

}  // namespace facet::change
