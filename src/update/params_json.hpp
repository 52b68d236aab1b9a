#pragma once
// Internal: update parameters to and from a JSON value (the tracker config, updateParamsFromJson).
#include <nlohmann/json.hpp>

#include <string>

#include "facet/update/update.hpp"

namespace facet::update {

/// Any field optional; throws facet::Error (kInvalidFile) naming `context` and the field on an
/// unknown key, a mistyped value, a count out of range or a negative or non-finite distance or time.
UpdateParams paramsFromJson(const nlohmann::json& j, const std::string& context);
/// Every field.
nlohmann::json paramsToJson(const UpdateParams& params);

}  // namespace facet::update
