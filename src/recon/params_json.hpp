#pragma once
// Internal: reconstruction parameters to and from a JSON value (the tracker config,
// reconstructParamsFromJson).
#include <nlohmann/json.hpp>

#include <string>

#include "facet/recon/reconstruct.hpp"

namespace facet::recon {

/// {"segmentation": {...}, "faces": {...}, "limits": {...}, "validate": bool}, any field optional;
/// throws facet::Error (kInvalidFile) naming `context` and the field on an unknown key, a mistyped
/// value or a value out of range.
ReconstructParams paramsFromJson(const nlohmann::json& j, const std::string& context);
/// Every field.
nlohmann::json paramsToJson(const ReconstructParams& params);

}  // namespace facet::recon
