#pragma once
// Internal: change parameters to and from a JSON value (loadChangeParams, the tracker config, reports).
#include <nlohmann/json.hpp>

#include <string>

#include "facet/change/change.hpp"

namespace facet::change {

/// {"eta": {...}, "phi": {...}}, any field optional; throws facet::Error (kInvalidFile) naming
/// `context` and the field on an unknown key, a mistyped value or a value out of range.
ChangeParams paramsFromJson(const nlohmann::json& j, const std::string& context);
/// Every field, angles in degrees.
nlohmann::json paramsToJson(const ChangeParams& params);

}  // namespace facet::change
