#pragma once
/// @file
/// The update's parameters (the deletion policy and its distances) to and from JSON, the way every module's parameters are read and written
/// (change, update, recon, registration, recog, nbv: `paramsFromJson`, `paramsToJson`, `loadParams`).

#include <facet/update/update.hpp>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace facet::update {

/// {"policy", "rings", "aging_views", "aging_seconds", "closure_gap_m", "companion_reach_m",
/// "snap_tol_m", "validate"}, any field optional. Throws facet::Error (kInvalidFile) naming `context`
/// and the field on an unknown key, a mistyped value, a count out of range or a negative or
/// non-finite distance or time.
UpdateParams paramsFromJson(const nlohmann::json& j, const std::string& context);
/// Every field; paramsFromJson(paramsToJson(p)) gives p back.
nlohmann::json paramsToJson(const UpdateParams& params);
/// paramsFromJson of a file (kInvalidFile naming it when it cannot be read or parsed).
UpdateParams loadParams(const std::filesystem::path& path);

}  // namespace facet::update
