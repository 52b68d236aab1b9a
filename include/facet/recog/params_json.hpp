#pragma once
/// @file
/// The recogniser's parameters to and from JSON, the way every module's parameters are read and
/// written (change, update, recon, registration, recog, nbv: `paramsFromJson`, `paramsToJson`,
/// `loadParams`). Angles are radians, as in RecognizerParams (the keys say so: `_rad`).

#include <facet/recog/recognizer.hpp>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace facet::recog {

/// {"normal_angle_max_rad", "plane_distance_max_m", ..., "use_table"}, any field optional. Throws
/// facet::Error (kInvalidFile) naming `context` and the field on an unknown key, a mistyped value or a
/// value out of range (a length below 0, a share outside [0, 1], an angle outside [0, π/2]).
RecognizerParams paramsFromJson(const nlohmann::json& j, const std::string& context);
/// Every field; paramsFromJson(paramsToJson(p)) gives p back.
nlohmann::json paramsToJson(const RecognizerParams& params);
/// paramsFromJson of a file (kInvalidFile naming it when it cannot be read or parsed).
RecognizerParams loadParams(const std::filesystem::path& path);

}  // namespace facet::recog
