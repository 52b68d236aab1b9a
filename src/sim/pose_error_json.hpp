#pragma once
// Internal to sim: the "pose_error" block of a scenario file (docs/simulation.md), read and written
// by scenario.cpp.
#include <facet/sim/pose_error.hpp>

#include <nlohmann/json.hpp>

#include <string>

namespace facet::sim::detail {

// Either a level name ("none", "robot") or an object {"level": optional, default "robot", and any
// field of PoseErrorParams}; `context` prefixes every error, which names the field.
PoseErrorParams parsePoseError(const nlohmann::json& j, const std::string& context);
nlohmann::json poseErrorJson(const PoseErrorParams& params);

}  // namespace facet::sim::detail
