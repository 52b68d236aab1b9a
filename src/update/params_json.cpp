// Update parameters to and from JSON: every field written, every field read and checked.
#include "facet/update/params_json.hpp"

#include <fmt/format.h>

#include <cmath>
#include <utility>

#include "core/file_error.hpp"
#include "core/json_util.hpp"
#include "facet/core/error.hpp"

namespace facet::update {
namespace {

// The builder's range of BuildParams::snap_tol_m: 0 (no snapping) or [1e-9, 0.1] metres.
constexpr double kSnapMin_m = 1e-9;
constexpr double kSnapMax_m = 0.1;

// Counts are integers in range (nlohmann's value<int> on 1e300 is undefined behaviour); distances
// and times are finite and not negative.
UpdateParams readFields(const nlohmann::json& j, const std::string& context) {
  UpdateParams u;
  if (auto it = j.find("policy"); it != j.end()) {
    if (!it->is_string()) throw Error(fmt::format("{}: 'policy' must be a string", context), ErrorCode::kInvalidFile);
    try {
      // A policy name the file gets wrong is a bad file, like every other field here.
      u.policy = core::asFileError([&] { return deletionPolicyFromString(it->get<std::string>()); });
    } catch (const Error& e) {
      throw e.withContext(context + ".policy");
    }
  }
  if (auto it = j.find("rings"); it != j.end())
    u.rings = static_cast<int>(json::integer(*it, 0, 1000, context + ".rings"));
  if (auto it = j.find("aging_views"); it != j.end()) {
    u.aging_views = static_cast<int>(json::integer(*it, 0, 1 << 30, context + ".aging_views"));
  }
  u.aging_seconds = json::numberOr(j, "aging_seconds", u.aging_seconds, context);
  u.closure_gap_m = json::numberOr(j, "closure_gap_m", u.closure_gap_m, context);
  u.companion_reach_m = json::numberOr(j, "companion_reach_m", u.companion_reach_m, context);
  u.snap_tol_m = json::numberOr(j, "snap_tol_m", u.snap_tol_m, context);
  u.validate = json::booleanOr(j, "validate", u.validate, context);
  return u;
}

}  // namespace

UpdateParams paramsFromJson(const nlohmann::json& j, const std::string& context) {
  json::expectKeys(j,
                   {"policy", "rings", "aging_views", "aging_seconds", "closure_gap_m", "companion_reach_m",
                    "snap_tol_m", "validate"},
                   context);
  UpdateParams u = readFields(j, context);
  for (const auto& [name, value] :
       {std::pair{"aging_seconds", u.aging_seconds}, std::pair{"closure_gap_m", u.closure_gap_m},
        std::pair{"companion_reach_m", u.companion_reach_m}}) {
    if (!(value >= 0.0) || !std::isfinite(value)) {
      throw Error(fmt::format("{}.{} must be finite and not negative, not {}", context, name, value),
                  ErrorCode::kInvalidFile);
    }
  }
  if (!(u.snap_tol_m == 0.0 || (u.snap_tol_m >= kSnapMin_m && u.snap_tol_m <= kSnapMax_m))) {
    throw Error(
        fmt::format("{}.snap_tol_m must be 0 or in [{}, {}] m, not {}", context, kSnapMin_m, kSnapMax_m, u.snap_tol_m),
        ErrorCode::kInvalidFile);
  }
  return u;
}

nlohmann::json paramsToJson(const UpdateParams& p) {
  return {{"policy", toString(p.policy)},     {"rings", p.rings},
          {"aging_views", p.aging_views},     {"aging_seconds", p.aging_seconds},
          {"closure_gap_m", p.closure_gap_m}, {"companion_reach_m", p.companion_reach_m},
          {"snap_tol_m", p.snap_tol_m},       {"validate", p.validate}};
}

UpdateParams loadParams(const std::filesystem::path& path) {
  return paramsFromJson(json::readFile(path), path.string());
}

}  // namespace facet::update
