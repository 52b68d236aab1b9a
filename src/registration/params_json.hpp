#pragma once
// Internal: registration parameters to and from a JSON value (the tracker config, reports).
#include <nlohmann/json.hpp>

#include <string>

#include "facet/registration/registration.hpp"

namespace facet::registration {

/// Any field optional; throws facet::Error (kInvalidFile) naming `context` and the field on an
/// unknown key, a mistyped value or a value out of range (RegistrationParams::check).
RegistrationParams paramsFromJson(const nlohmann::json& j, const std::string& context);
/// Every field.
nlohmann::json paramsToJson(const RegistrationParams& params);

}  // namespace facet::registration
