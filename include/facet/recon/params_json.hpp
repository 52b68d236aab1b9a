#pragma once
/// @file
/// The reconstruction's parameters to and from JSON, the way every module's parameters are read and written
/// (change, update, recon, registration, recog, nbv: `paramsFromJson`, `paramsToJson`, `loadParams`).

#include <facet/recon/reconstruct.hpp>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace facet::recon {

/// {"segmentation": {...}, "faces": {...}, "limits": {...}, "validate": bool}, any field optional.
/// Throws facet::Error (kInvalidFile) naming `context` and the field on an unknown key, a mistyped
/// value or a value out of range.
ReconstructParams paramsFromJson(const nlohmann::json& j, const std::string& context);
/// Every field; paramsFromJson(paramsToJson(p)) gives p back.
nlohmann::json paramsToJson(const ReconstructParams& params);
/// paramsFromJson of a file (kInvalidFile naming it when it cannot be read or parsed).
ReconstructParams loadParams(const std::filesystem::path& path);

}  // namespace facet::recon
