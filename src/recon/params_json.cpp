// Reconstruction parameters to and from JSON. One table per struct names each field with its key and
// range, and serves the reader, the writer and the check for unknown keys alike, so that no field
// can be written but not read.
#include "facet/recon/params_json.hpp"

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/json_util.hpp"
#include "facet/core/error.hpp"

namespace facet::recon {
namespace {

enum class Range {
  kNonNegative,  // finite, ≥ 0
  kPositive,     // finite, > 0
  kFraction,     // in [0, 1]
  kSnap,         // BuildParams::snap_tol_m as the builder takes it, and > 0: [1e-9, 0.1] m
};

template <typename P>
struct Real {
  const char* key;
  double P::*field;
  Range range;
};

template <typename P>
struct Count {
  const char* key;
  int P::*field;
  std::int64_t lo, hi;
};

// Pixel and cell distances stay within an image side (the intrinsics allow 65,536 pixels).
constexpr std::int64_t kImageSide_px = 1 << 16;
constexpr std::int64_t kCountMax = 1 << 30;

using S = SegmentationParams;
constexpr std::array kSegmentationReals{
    Real<S>{"cell_valid_fraction", &S::cell_valid_fraction, Range::kFraction},
    Real<S>{"sigma_min_m", &S::sigma_min_m, Range::kPositive},
    Real<S>{"sigma_k_per_m", &S::sigma_k_per_m, Range::kNonNegative},
    Real<S>{"cell_rms_max_sigma", &S::cell_rms_max_sigma, Range::kNonNegative},
    Real<S>{"grow_angle_max_rad", &S::grow_angle_max_rad, Range::kNonNegative},
    Real<S>{"grow_dist_max_sigma", &S::grow_dist_max_sigma, Range::kNonNegative},
    Real<S>{"merge_angle_max_rad", &S::merge_angle_max_rad, Range::kNonNegative},
    Real<S>{"merge_rms_max_sigma", &S::merge_rms_max_sigma, Range::kNonNegative},
    Real<S>{"merge_angle_sigma_k", &S::merge_angle_sigma_k, Range::kNonNegative},
    Real<S>{"merge_angle_cap_rad", &S::merge_angle_cap_rad, Range::kNonNegative},
    Real<S>{"pixel_dist_max_sigma", &S::pixel_dist_max_sigma, Range::kNonNegative},
    Real<S>{"strip_max_px", &S::strip_max_px, Range::kNonNegative},
    Real<S>{"strip_border_fraction", &S::strip_border_fraction, Range::kFraction},
    Real<S>{"gap_fill_dist_max_sigma", &S::gap_fill_dist_max_sigma, Range::kNonNegative},
};
constexpr std::array kSegmentationCounts{
    Count<S>{"cell_size_px", &S::cell_size_px, 2, kImageSide_px},  // segment.cpp needs 2 at least
    Count<S>{"min_region_cells", &S::min_region_cells, 0, kCountMax},
    Count<S>{"merge_gap_cells", &S::merge_gap_cells, 0, kImageSide_px},
    Count<S>{"min_segment_px", &S::min_segment_px, 1, kCountMax},  // reconstruct needs 1 at least
    Count<S>{"gap_fill_px", &S::gap_fill_px, 0, kImageSide_px},
    Count<S>{"bridge_gap_px", &S::bridge_gap_px, 0, kImageSide_px},
};

using F = FaceParams;
constexpr std::array kFaceReals{
    Real<F>{"simplify_tol_m", &F::simplify_tol_m, Range::kNonNegative},
    Real<F>{"simplify_tol_per_m", &F::simplify_tol_per_m, Range::kNonNegative},
    Real<F>{"crease_angle_min_rad", &F::crease_angle_min_rad, Range::kNonNegative},
    Real<F>{"crease_gap_m", &F::crease_gap_m, Range::kNonNegative},
    Real<F>{"crease_gap_per_m2", &F::crease_gap_per_m2, Range::kNonNegative},
    Real<F>{"crease_fraction_min", &F::crease_fraction_min, Range::kFraction},
    Real<F>{"corner_dist_max_m", &F::corner_dist_max_m, Range::kNonNegative},
    Real<F>{"min_area_m2", &F::min_area_m2, Range::kNonNegative},
    Real<F>{"min_hole_area_m2", &F::min_hole_area_m2, Range::kNonNegative},
    Real<F>{"max_incidence_rad", &F::max_incidence_rad, Range::kNonNegative},
    Real<F>{"snap_tol_m", &F::snap_tol_m, Range::kSnap},
};
constexpr std::array<Count<F>, 0> kFaceCounts{};

using L = DepthLimits;
constexpr std::array kLimitReals{
    Real<L>{"depth_min_m", &L::depth_min_m, Range::kNonNegative},
    Real<L>{"depth_max_m", &L::depth_max_m, Range::kPositive},
};
constexpr std::array<Count<L>, 0> kLimitCounts{};

constexpr double kSnapMin_m = 1e-9;
constexpr double kSnapMax_m = 0.1;

bool inRange(double v, Range range) {
  switch (range) {
    case Range::kNonNegative:
      return std::isfinite(v) && v >= 0.0;
    case Range::kPositive:
      return std::isfinite(v) && v > 0.0;
    case Range::kFraction:
      return v >= 0.0 && v <= 1.0;
    case Range::kSnap:
      return v >= kSnapMin_m && v <= kSnapMax_m;
  }
  return false;
}

const char* describe(Range range) {
  switch (range) {
    case Range::kNonNegative:
      return "finite and not negative";
    case Range::kPositive:
      return "finite and positive";
    case Range::kFraction:
      return "a fraction in [0, 1]";
    case Range::kSnap:
      return "in [1e-9, 0.1] m";
  }
  return "";
}

// The members of the object `j` that the tables name, each checked; any other member is an error.
template <typename P, std::size_t NR, std::size_t NC>
void readObject(const nlohmann::json& j, const std::string& context, const std::array<Real<P>, NR>& reals,
                const std::array<Count<P>, NC>& counts, P& p) {
  std::vector<const char*> keys;
  for (const auto& r : reals) keys.push_back(r.key);
  for (const auto& c : counts) keys.push_back(c.key);
  json::expectKeys(j, keys, context);
  for (const auto& r : reals) {
    if (!j.contains(r.key)) continue;
    const double v = json::numberOr(j, r.key, p.*r.field, context);
    if (!inRange(v, r.range)) {
      throw Error(fmt::format("{}.{} must be {}, not {}", context, r.key, describe(r.range), v),
                  ErrorCode::kInvalidFile);
    }
    p.*r.field = v;
  }
  for (const auto& c : counts) {
    if (!j.contains(c.key)) continue;
    p.*c.field = static_cast<int>(json::integer(j.at(c.key), c.lo, c.hi, fmt::format("{}.{}", context, c.key)));
  }
}

template <typename P, std::size_t NR, std::size_t NC>
nlohmann::json writeObject(const P& p, const std::array<Real<P>, NR>& reals, const std::array<Count<P>, NC>& counts) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& r : reals) j[r.key] = p.*r.field;
  for (const auto& c : counts) j[c.key] = p.*c.field;
  return j;
}

}  // namespace

ReconstructParams paramsFromJson(const nlohmann::json& j, const std::string& context) {
  json::expectKeys(j, {"segmentation", "faces", "limits", "validate"}, context);
  ReconstructParams p;
  if (auto it = j.find("segmentation"); it != j.end()) {
    readObject(*it, context + ": segmentation", kSegmentationReals, kSegmentationCounts, p.segmentation);
  }
  if (auto it = j.find("faces"); it != j.end()) readObject(*it, context + ": faces", kFaceReals, kFaceCounts, p.faces);
  if (auto it = j.find("limits"); it != j.end())
    readObject(*it, context + ": limits", kLimitReals, kLimitCounts, p.limits);
  if (!(p.limits.depth_max_m > p.limits.depth_min_m)) {
    throw Error(fmt::format("{}: limits.depth_max_m ({}) must exceed limits.depth_min_m ({})", context,
                            p.limits.depth_max_m, p.limits.depth_min_m),
                ErrorCode::kInvalidFile);
  }
  p.validate = json::booleanOr(j, "validate", p.validate, context);
  return p;
}

nlohmann::json paramsToJson(const ReconstructParams& p) {
  return {{"segmentation", writeObject(p.segmentation, kSegmentationReals, kSegmentationCounts)},
          {"faces", writeObject(p.faces, kFaceReals, kFaceCounts)},
          {"limits", writeObject(p.limits, kLimitReals, kLimitCounts)},
          {"validate", p.validate}};
}

ReconstructParams loadParams(const std::filesystem::path& path) {
  return paramsFromJson(json::readFile(path), path.string());
}

}  // namespace facet::recon
