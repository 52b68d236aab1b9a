// Change parameters (η, ϕ) to and from JSON: every field written, every field read and checked.
#include "facet/change/params_json.hpp"

#include <fmt/format.h>

#include <cmath>
#include <numbers>
#include <utility>

#include "core/json_util.hpp"
#include "facet/scene/params_json.hpp"
#include "facet/core/error.hpp"

namespace facet::change {
namespace {

void readPhi(const nlohmann::json& j, const std::string& context, VisibilityParams& phi) {
  const std::string ctx = context + ": phi";
  json::expectKeys(j,
                   {"depth_tol_m", "depth_tol_per_m2", "seen_pixels_min", "seen_fraction_min", "seen_through_min",
                    "present_fraction_min", "explained_fraction_min", "through_margin", "supersede_fit_ratio",
                    "supersede_fit_margin_m", "supersede_cover_min", "pose_sigma_k"},
                   ctx);
  phi.depth_tol_m = json::numberOr(j, "depth_tol_m", phi.depth_tol_m, ctx);
  phi.depth_tol_per_m2 = json::numberOr(j, "depth_tol_per_m2", phi.depth_tol_per_m2, ctx);
  if (auto n = j.find("seen_pixels_min"); n != j.end()) {
    phi.seen_pixels_min = static_cast<int>(json::integer(*n, 0, 1 << 30, context + ": phi.seen_pixels_min"));
  }
  phi.seen_fraction_min = json::numberOr(j, "seen_fraction_min", phi.seen_fraction_min, ctx);
  phi.seen_through_min = json::numberOr(j, "seen_through_min", phi.seen_through_min, ctx);
  phi.present_fraction_min = json::numberOr(j, "present_fraction_min", phi.present_fraction_min, ctx);
  phi.explained_fraction_min = json::numberOr(j, "explained_fraction_min", phi.explained_fraction_min, ctx);
  phi.through_margin = json::numberOr(j, "through_margin", phi.through_margin, ctx);
  phi.supersede_fit_ratio = json::numberOr(j, "supersede_fit_ratio", phi.supersede_fit_ratio, ctx);
  phi.supersede_fit_margin_m = json::numberOr(j, "supersede_fit_margin_m", phi.supersede_fit_margin_m, ctx);
  phi.supersede_cover_min = json::numberOr(j, "supersede_cover_min", phi.supersede_cover_min, ctx);
  phi.pose_sigma_k = json::numberOr(j, "pose_sigma_k", phi.pose_sigma_k, ctx);
}

void checkRanges(const ChangeParams& p, const std::string& context) {
  if (!(p.eta.normal_angle_max_rad > 0) || !(p.eta.plane_distance_max_m > 0) || !(p.eta.overlap_min > 0) ||
      !(p.phi.depth_tol_m > 0) || !(p.phi.depth_tol_per_m2 >= 0) || !std::isfinite(p.eta.normal_angle_max_rad) ||
      !std::isfinite(p.eta.plane_distance_max_m) || !std::isfinite(p.phi.depth_tol_m) ||
      !std::isfinite(p.phi.depth_tol_per_m2)) {
    throw Error(fmt::format("{}: change parameters must be positive and finite (depth_tol_per_m2 may be 0)", context),
                ErrorCode::kInvalidFile);
  }
  if (!(p.phi.through_margin >= 1.0) || !std::isfinite(p.phi.through_margin)) {
    throw Error(
        fmt::format("{}: phi.through_margin must be a finite factor of at least 1 (of the depth tolerance), not {}",
                    context, p.phi.through_margin),
        ErrorCode::kInvalidFile);
  }
  // A face that fits no worse than C (a ratio below 1) would be replaced by any equal cut of it.
  if (!(p.phi.supersede_fit_ratio >= 1.0) || !std::isfinite(p.phi.supersede_fit_ratio) ||
      !(p.phi.supersede_fit_margin_m >= 0.0) || !std::isfinite(p.phi.supersede_fit_margin_m)) {
    throw Error(
        fmt::format("{}: phi.supersede_fit_ratio must be a finite factor of at least 1 and phi.supersede_fit_margin_m "
                    "a finite distance of at least 0, not {} and {}",
                    context, p.phi.supersede_fit_ratio, p.phi.supersede_fit_margin_m),
        ErrorCode::kInvalidFile);
  }
  if (!(p.phi.pose_sigma_k >= 0.0) || !std::isfinite(p.phi.pose_sigma_k)) {
    throw Error(
        fmt::format("{}: phi.pose_sigma_k must be a finite factor of at least 0, not {}", context, p.phi.pose_sigma_k),
        ErrorCode::kInvalidFile);
  }
  // Shares of a face's pixels or area: a fraction outside [0, 1] would make a set empty or total.
  for (const auto& [name, value] :
       {std::pair{"eta.overlap_min", p.eta.overlap_min}, std::pair{"phi.seen_fraction_min", p.phi.seen_fraction_min},
        std::pair{"phi.seen_through_min", p.phi.seen_through_min},
        std::pair{"phi.present_fraction_min", p.phi.present_fraction_min},
        std::pair{"phi.explained_fraction_min", p.phi.explained_fraction_min},
        std::pair{"phi.supersede_cover_min", p.phi.supersede_cover_min}}) {
    if (!(value >= 0.0 && value <= 1.0)) {
      throw Error(fmt::format("{}: {} must be a fraction in [0, 1], not {}", context, name, value),
                  ErrorCode::kInvalidFile);
    }
  }
}

}  // namespace

ChangeParams paramsFromJson(const nlohmann::json& j, const std::string& context) {
  json::expectKeys(j, {"eta", "phi"}, context);
  ChangeParams p;
  if (auto it = j.find("eta"); it != j.end()) p.eta = scene::correspondenceFromJson(*it, context + ": eta", p.eta);
  if (auto it = j.find("phi"); it != j.end()) readPhi(*it, context, p.phi);
  checkRanges(p, context);
  return p;
}

nlohmann::json paramsToJson(const ChangeParams& p) {
  return {{"eta", scene::correspondenceToJson(p.eta)},
          {"phi",
           {{"depth_tol_m", p.phi.depth_tol_m},
            {"depth_tol_per_m2", p.phi.depth_tol_per_m2},
            {"seen_pixels_min", p.phi.seen_pixels_min},
            {"seen_fraction_min", p.phi.seen_fraction_min},
            {"seen_through_min", p.phi.seen_through_min},
            {"present_fraction_min", p.phi.present_fraction_min},
            {"explained_fraction_min", p.phi.explained_fraction_min},
            {"through_margin", p.phi.through_margin},
            {"supersede_fit_ratio", p.phi.supersede_fit_ratio},
            {"supersede_fit_margin_m", p.phi.supersede_fit_margin_m},
            {"supersede_cover_min", p.phi.supersede_cover_min},
            {"pose_sigma_k", p.phi.pose_sigma_k}}}};
}

ChangeParams loadParams(const std::filesystem::path& path) {
  return paramsFromJson(json::readFile(path), path.string());
}

}  // namespace facet::change
