#pragma once
// Internal: change parameters from a JSON value (used by loadChangeParams and the tracker config).
#include <nlohmann/json.hpp>

#include <string>

#include "facet/change/change.hpp"

namespace facet::change {

ChangeParams paramsFromJson(const nlohmann::json& j, const std::string& context);

}  // namespace facet::change
