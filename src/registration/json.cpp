// Registration parameters and results as JSON: every field written, every field read and checked.
#include <fmt/format.h>

#include <limits>
#include <numbers>

#include "core/file_error.hpp"
#include "core/json_util.hpp"
#include "facet/core/error.hpp"
#include "facet/registration/params_json.hpp"

namespace facet::registration {
namespace {

constexpr const char* kKeys[] = {
    "enabled",          "max_translation_m", "max_rotation_deg", "prior_translation_m", "prior_rotation_deg",
    "search_angle_deg", "search_distance_m", "inlier_angle_deg", "inlier_distance_m",   "min_face_area_m2",
    "hypotheses",       "iterations",        "robust_scale_m",   "plane_sigma_m",       "seed",
    "verify_depth"};

}  // namespace

RegistrationParams paramsFromJson(const nlohmann::json& j, const std::string& context) {
  json::expectKeys(j, kKeys, context);
  RegistrationParams p;
  p.enabled = json::booleanOr(j, "enabled", p.enabled, context);
  p.verify_depth = json::booleanOr(j, "verify_depth", p.verify_depth, context);
  for (auto [key, field] :
       {std::pair{"max_translation_m", &p.max_translation_m}, std::pair{"max_rotation_deg", &p.max_rotation_deg},
        std::pair{"prior_translation_m", &p.prior_translation_m},
        std::pair{"prior_rotation_deg", &p.prior_rotation_deg}, std::pair{"search_angle_deg", &p.search_angle_deg},
        std::pair{"search_distance_m", &p.search_distance_m}, std::pair{"inlier_angle_deg", &p.inlier_angle_deg},
        std::pair{"inlier_distance_m", &p.inlier_distance_m}, std::pair{"min_face_area_m2", &p.min_face_area_m2},
        std::pair{"robust_scale_m", &p.robust_scale_m}, std::pair{"plane_sigma_m", &p.plane_sigma_m}}) {
    *field = json::numberOr(j, key, *field, context);
  }
  if (auto it = j.find("hypotheses"); it != j.end())
    p.hypotheses = static_cast<int>(json::integer(*it, 0, 100000, context + ".hypotheses"));
  if (auto it = j.find("iterations"); it != j.end())
    p.iterations = static_cast<int>(json::integer(*it, 1, 1000, context + ".iterations"));
  if (auto it = j.find("seed"); it != j.end()) {
    p.seed =
        static_cast<std::uint64_t>(json::integer(*it, 0, std::numeric_limits<std::int64_t>::max(), context + ".seed"));
  }
  try {
    // A value out of range in the file makes it a bad file (kInvalidFile), as the header says.
    core::asFileError([&] { p.check(); });
  } catch (const Error& e) {
    throw e.withContext(context);
  }
  return p;
}

nlohmann::json paramsToJson(const RegistrationParams& p) {
  return {{"enabled", p.enabled},
          {"max_translation_m", p.max_translation_m},
          {"max_rotation_deg", p.max_rotation_deg},
          {"prior_translation_m", p.prior_translation_m},
          {"prior_rotation_deg", p.prior_rotation_deg},
          {"search_angle_deg", p.search_angle_deg},
          {"search_distance_m", p.search_distance_m},
          {"inlier_angle_deg", p.inlier_angle_deg},
          {"inlier_distance_m", p.inlier_distance_m},
          {"min_face_area_m2", p.min_face_area_m2},
          {"hypotheses", p.hypotheses},
          {"iterations", p.iterations},
          {"robust_scale_m", p.robust_scale_m},
          {"plane_sigma_m", p.plane_sigma_m},
          {"seed", p.seed},
          {"verify_depth", p.verify_depth}};
}

RegistrationParams loadParams(const std::filesystem::path& path) {
  return paramsFromJson(json::readFile(path), path.string());
}

nlohmann::json RegistrationResult::toJson() const {
  constexpr double kDeg = std::numbers::pi / 180.0;
  nlohmann::json j = {{"used", used},
                      {"refused", refused ? nlohmann::json(*refused) : nlohmann::json(nullptr)},
                      {"kept_reported", kept_reported},
                      {"translation_mm", translation_m * 1e3},
                      {"rotation_deg", rotation_deg},
                      {"sigma_rotation_deg", {sigma(0) / kDeg, sigma(1) / kDeg, sigma(2) / kDeg}},
                      {"sigma_translation_mm", {sigma(3) * 1e3, sigma(4) * 1e3, sigma(5) * 1e3}},
                      {"constrained_axes", constrained_axes},
                      {"current_faces", current_faces},
                      {"matched_faces", matched_faces},
                      {"current_area_m2", current_area_m2},
                      {"matched_area_m2", matched_area_m2},
                      {"reported_area_m2", reported_area_m2},
                      {"rms_mm", rms_m * 1e3},
                      {"hypotheses", hypotheses_scored},
                      {"iterations", iterations},
                      {"ms", ms}};
  j["correction"] = json::fromPose(correction);
  return j;
}

}  // namespace facet::registration
