// The classification overlay for a person: set colours over the depth, every face outlined, and a
// legend with the set sizes. OpenCV draws only the legend (text); it stays private to this file.
#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/image_io.hpp"
#include "facet/change/change.hpp"
#include "facet/core/error.hpp"

namespace facet::change {
namespace {

using Rgb = std::array<std::uint8_t, 3>;

// Set colours (unshaded; the overlay darkens them with depth). The legend shows the same values.
constexpr Rgb kAddedRgb{38, 89, 255};
constexpr Rgb kValidatedRgb{26, 217, 51};
constexpr Rgb kRemovedRgb{255, 38, 26};
constexpr Rgb kOccludedRgb{115, 115, 115};
constexpr Rgb kDepthOnlyRgb{204, 204, 204};  // C's surface where W shows nothing and C adds nothing
// Near black, so an outline reads as a line on every set colour and differs from "no surface" (0).
constexpr Rgb kBoundaryRgb{20, 20, 20};
constexpr Rgb kLegendBoxRgb{245, 245, 245};
constexpr Rgb kLegendTextRgb{0, 0, 0};

// Which face decides a pixel's colour; world and current IDs are kept apart (a current face 3 next to
// world face 3 is still two patches). kNoSurface where neither projection shows anything.
using PatchKey = std::uint64_t;
constexpr PatchKey kNoSurface = std::numeric_limits<PatchKey>::max();
constexpr PatchKey kCurrentBit = PatchKey{1} << 32;

struct LegendRow {
  std::string label;
  Rgb colour;
  std::size_t count;
};

std::vector<brep::FaceId> sorted(std::vector<brep::FaceId> v) {
  std::sort(v.begin(), v.end());
  return v;
}

bool contains(const std::vector<brep::FaceId>& sorted_ids, brep::FaceId id) {
  return std::binary_search(sorted_ids.begin(), sorted_ids.end(), id);
}

// Fills rgb with each pixel's set colour, shaded by depth (near bright, far dark), and keys with the
// face that decided it.
void paintSets(const ChangeSet& changes, const scene::Projection& pw, const scene::Projection& pc,
               std::vector<std::uint8_t>& rgb, std::vector<PatchKey>& keys) {
  const auto validated = sorted(changes.validated), removed = sorted(changes.removed), added = sorted(changes.added);
  float zmin_m = std::numeric_limits<float>::infinity(), zmax_m = 0;
  for (std::size_t k = 0; k < pw.depth_m.size(); ++k) {
    for (float z_m : {pw.depth_m[k], pc.depth_m[k]}) {
      if (std::isfinite(z_m)) {
        zmin_m = std::min(zmin_m, z_m);
        zmax_m = std::max(zmax_m, z_m);
      }
    }
  }
  for (std::size_t k = 0; k < pw.face_id.size(); ++k) {
    const float z_m = std::min(pw.depth_m[k], pc.depth_m[k]);
    if (!std::isfinite(z_m)) continue;
    Rgb c = kDepthOnlyRgb;
    keys[k] = kCurrentBit | pc.face_id[k];
    // C's surface in front (or alone) shows what is new; else the world face's fate.
    if (pc.face_id[k] != brep::kNoFace && pc.depth_m[k] <= pw.depth_m[k] && contains(added, pc.face_id[k])) {
      c = kAddedRgb;
    } else if (pw.face_id[k] != brep::kNoFace) {
      const brep::FaceId f = pw.face_id[k];
      c = contains(validated, f) ? kValidatedRgb : contains(removed, f) ? kRemovedRgb : kOccludedRgb;
      keys[k] = f;
    }
    const float shade = zmax_m > zmin_m ? 1.0f - 0.6f * (z_m - zmin_m) / (zmax_m - zmin_m) : 1.0f;
    for (std::size_t i = 0; i < 3; ++i) {
      rgb[3 * k + i] = static_cast<std::uint8_t>(std::lround(shade * static_cast<float>(c[i])));
    }
  }
}

// Outlines every patch: a surface pixel whose deciding face differs from a 4-neighbour's goes dark, so
// adjacent faces of one set stay apart. Reads keys only, so the order of writes does not matter.
void drawBoundaries(int width, int height, const std::vector<PatchKey>& keys, std::vector<std::uint8_t>& rgb) {
  const auto at = [width](int i, int j) {
    return static_cast<std::size_t>(j) * static_cast<std::size_t>(width) + static_cast<std::size_t>(i);
  };
  for (int j = 0; j < height; ++j) {
    for (int i = 0; i < width; ++i) {
      const PatchKey key = keys[at(i, j)];
      if (key == kNoSurface) continue;  // the background stays black
      const bool edge = (i > 0 && keys[at(i - 1, j)] != key) || (i + 1 < width && keys[at(i + 1, j)] != key) ||
                        (j > 0 && keys[at(i, j - 1)] != key) || (j + 1 < height && keys[at(i, j + 1)] != key);
      if (!edge) continue;
      std::copy(kBoundaryRgb.begin(), kBoundaryRgb.end(), rgb.begin() + static_cast<std::ptrdiff_t>(3 * at(i, j)));
    }
  }
}

cv::Scalar toScalar(const Rgb& c) {
  return {static_cast<double>(c[0]), static_cast<double>(c[1]), static_cast<double>(c[2])};
}

// A swatch and "label count" per row in a solid box at the top-left corner. Text scales with the image
// height so the legend is legible on a sensor image and still fits a small one.
void drawLegend(const std::vector<LegendRow>& rows, int width, int height, std::vector<std::uint8_t>& rgb) {
  // Wraps the buffer without copying; channel order is whatever the Scalars say (here R, G, B).
  cv::Mat image(height, width, CV_8UC3, rgb.data());
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  const double scale = std::clamp(height / 800.0, 0.35, 1.0);
  const int thickness = scale >= 0.7 ? 2 : 1;
  int baseline_px = 0;
  const cv::Size glyph_px = cv::getTextSize("0", font, scale, thickness, &baseline_px);
  const int row_px = glyph_px.height + baseline_px + 4, margin_px = 4, swatch_px = glyph_px.height + 2;
  std::vector<std::string> texts;
  int text_w_px = 0;
  for (const auto& row : rows) {
    texts.push_back(fmt::format("{} {}", row.label, row.count));
    text_w_px = std::max(text_w_px, cv::getTextSize(texts.back(), font, scale, thickness, &baseline_px).width);
  }
  const int rows_n = static_cast<int>(rows.size());
  const cv::Rect box(margin_px, margin_px, 3 * margin_px + swatch_px + text_w_px, 2 * margin_px + rows_n * row_px);
  cv::rectangle(image, box, toScalar(kLegendBoxRgb), cv::FILLED);
  cv::rectangle(image, box, toScalar(kBoundaryRgb), 1);
  for (int r = 0; r < rows_n; ++r) {
    const std::size_t ru = static_cast<std::size_t>(r);
    const int top_px = box.y + margin_px + r * row_px;
    const cv::Rect swatch(box.x + margin_px, top_px + (row_px - swatch_px) / 2, swatch_px, swatch_px);
    cv::rectangle(image, swatch, toScalar(rows[ru].colour), cv::FILLED);
    cv::rectangle(image, swatch, toScalar(kBoundaryRgb), 1);
    const cv::Point text_origin(swatch.x + swatch_px + margin_px, top_px + (row_px + glyph_px.height) / 2);
    cv::putText(image, texts[ru], text_origin, font, scale, toScalar(kLegendTextRgb), thickness, cv::LINE_AA);
  }
}

}  // namespace

void writeOverlayPng(const ChangeSet& changes, const scene::Projection& pw, const scene::Projection& pc,
                     const std::filesystem::path& path, const std::vector<std::uint8_t>* background_rgb) {
  const std::size_t pixels = static_cast<std::size_t>(pw.width) * static_cast<std::size_t>(pw.height);
  if (pc.width != pw.width || pc.height != pw.height || pw.face_id.size() != pixels || pw.depth_m.size() != pixels ||
      pc.face_id.size() != pixels || pc.depth_m.size() != pixels) {
    throw Error(fmt::format("{}: overlay needs two projections of one size, got {} x {} and {} x {}", path.string(),
                            pw.width, pw.height, pc.width, pc.height));
  }
  std::vector<std::uint8_t> rgb(3 * pixels, 0);
  std::vector<PatchKey> keys(pixels, kNoSurface);
  paintSets(changes, pw, pc, rgb, keys);
  if (background_rgb != nullptr) {
    if (background_rgb->size() != rgb.size()) {
      throw Error(fmt::format("{}: the colour image has {} bytes, the overlay {} x {} x 3", path.string(),
                              background_rgb->size(), pw.width, pw.height));
    }
    for (std::size_t i = 0; i < pixels; ++i) {
      for (std::size_t c = 0; c < 3; ++c) {
        const std::uint8_t bg = (*background_rgb)[3 * i + c];
        std::uint8_t& px = rgb[3 * i + c];
        px = keys[i] == kNoSurface ? bg : static_cast<std::uint8_t>((px + bg + 1) / 2);
      }
    }
  }
  drawBoundaries(pw.width, pw.height, keys, rgb);
  // One row per set; a new set is one more line here.
  const std::vector<LegendRow> legend{
      {"added", kAddedRgb, changes.added.size()},
      {"validated", kValidatedRgb, changes.validated.size()},
      {"removed", kRemovedRgb, changes.removed.size()},
      {"occluded", kOccludedRgb, changes.occluded.size()},
      {"explained", kDepthOnlyRgb, changes.explained.size()},
  };
  if (pixels > 0) drawLegend(legend, pw.width, pw.height, rgb);
  io::writePngRgb(path, pw.width, pw.height, rgb);
}

}  // namespace facet::change
