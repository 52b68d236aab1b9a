#pragma once
// Scenes and camera poses shared by the projection tests and benchmarks, and the comparison of two
// projections of one scene (GPU against CPU reference).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <string>

#include "facet/brep/shapes.hpp"
#include "facet/gpu/projection.hpp"
#include "facet/sensor/camera.hpp"

namespace facet::testing {

using sensor::lookAt;

/// A random table scene: boxes and prisms on a 1 m × 0.8 m table, no overlaps (grid cells).
inline brep::BRep randomScene(std::uint32_t seed, int objects) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<brep::shapes::TableObject> list;
  const int cols = 6, rows = 4;
  std::vector<int> cells(cols * rows);
  for (int i = 0; i < cols * rows; ++i) cells[static_cast<std::size_t>(i)] = i;
  std::shuffle(cells.begin(), cells.end(), rng);
  for (int k = 0; k < std::min(objects, cols * rows); ++k) {
    const int c = cells[static_cast<std::size_t>(k)];
    const double x = -0.5 + (c % cols + 0.5) * (1.0 / cols);
    const double y = -0.4 + (c / cols + 0.5) * (0.8 / rows);
    brep::Polygon2 fp;
    switch (k % 3) {
      case 0:
        fp.outer = brep::shapes::rectangle(0.05 + 0.07 * u(rng), 0.05 + 0.07 * u(rng));
        break;
      case 1:
        fp.outer = brep::shapes::regularPolygon(5 + static_cast<int>(u(rng) * 8), 0.03 + 0.03 * u(rng));
        break;
      default:
        fp.outer = brep::shapes::lShape(0.12, 0.1, 0.04);
        break;
    }
    list.push_back({fp, 0.03 + 0.15 * u(rng), x, y, u(rng) * 3.0, std::nullopt});
  }
  return brep::BRep::build(brep::shapes::tableScene(1.0, 0.8, list));
}

}  // namespace facet::testing

namespace facet::testing {

/// About `faces_wanted` faces: a square grid of boxes (5 faces each) on a 1 m × 1 m table.
inline brep::BRep boxGridScene(int faces_wanted, double shift_m = 0.0) {
  const int boxes = std::max(1, (faces_wanted - 1) / 5);
  const int n = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(boxes))));
  const double pitch = 0.9 / n;
  std::vector<brep::shapes::TableObject> objects;
  for (int k = 0; k < boxes; ++k) {
    const int i = k % n, j = k / n;
    objects.push_back({brep::Polygon2{brep::shapes::rectangle(0.55 * pitch, 0.45 * pitch), {}},
                       0.02 + 0.01 * ((i * 7 + j * 3) % 6), -0.45 + (i + 0.5) * pitch + shift_m,
                       -0.45 + (j + 0.5) * pitch, 0.2 * ((i + j) % 4), std::nullopt});
  }
  return brep::BRep::build(brep::shapes::tableScene(1.0, 1.0, objects));
}

}  // namespace facet::testing

namespace facet::testing {

/// What two rasterisers of one scene may differ by. Both sample pixel centres, so a face's pixels
/// differ only where a centre lies (within float rounding) on a triangle edge, where the GPU applies
/// the top-left rule and the CPU reference keeps the pixel for both triangles; a stereo-shadow flag
/// differs where the right camera's depth (D32 on the GPU, float on the CPU) is within rounding of the
/// tolerance. Measured, Vulkan (lavapipe) against projectReference, on randomScene seeds 0–199 with
/// the poses of AgreesWithCpuReferenceOnRandomScenes and on the 400-box scene: a face's count (of its
/// pixels, or of its pixels with one flag) differs by at most 3 px on faces under 300 px (3 of 99 px
/// the worst share) and at most 6 px on any face, never more than max(3 px, 1 %); at most 32 pixels
/// (0.009 %) differ in face ID and 37 in flags, on the 400-box scene (15 and 15 on the random ones);
/// once in the 200 scenes a 1-pixel sliver of a wall seen edge-on was drawn by one side only; no face
/// was measurable in one only. The defaults sit just above that.
struct AgreementBounds {
  std::size_t face_pixels_abs = 4;    ///< a face's count may differ by max(this, ...
  double face_pixels_rel = 0.015;     ///< ... this share of its larger count), per flag too
  std::size_t presence_min_px = 2;    ///< a face with this many pixels in one is present in the other
  double face_id_share_min = 0.9998;  ///< share of pixels with the same face ID (72 px of 752 × 480)
  double flags_share_min = 0.9998;    ///< share of pixels with the same flags
};

/// Per face: all its pixels, then those with each flag (kMeasurable ... kTooSmall).
inline constexpr std::array<const char*, 6> kAgreementChannels = {"pixels",  "measurable",    "out of range",
                                                                  "grazing", "stereo shadow", "too small"};

/// One face's count in a and b.
struct FaceCountDiff {
  brep::FaceId face = brep::kNoFace;
  std::size_t channel = 0;  ///< index into kAgreementChannels
  std::size_t a = 0, b = 0;
  double bound = 0.0;
  std::size_t diff() const { return a > b ? a - b : b - a; }
  std::string str() const {
    return fmt::format("face {} {} {} vs {} (bound ±{:.1f})", face, kAgreementChannels[channel], a, b, bound);
  }
};

/// The comparison of two projections a and b of one scene: the measured worst cases, and what broke
/// the bounds.
struct ProjectionAgreement {
  std::size_t pixels = 0;
  std::size_t face_id_differ = 0;  ///< pixels whose face IDs differ
  std::size_t flags_differ = 0;    ///< pixels whose flags differ
  FaceCountDiff largest;           ///< the largest |a − b| of any face and channel
  FaceCountDiff nearest_bound;     ///< the largest |a − b| / bound
  std::string violations;          ///< empty when within the bounds

  double faceIdShare() const {
    return pixels ? 1.0 - static_cast<double>(face_id_differ) / static_cast<double>(pixels) : 0.0;
  }
  double flagsShare() const {
    return pixels ? 1.0 - static_cast<double>(flags_differ) / static_cast<double>(pixels) : 0.0;
  }
  std::string summary() const {
    return fmt::format(
        "{} of {} pixels differ in face ID ({:.4f} % agree), {} in flags ({:.4f} % agree); "
        "largest per-face difference: {}; nearest its bound: {}",
        face_id_differ, pixels, 100.0 * faceIdShare(), flags_differ, 100.0 * flagsShare(), largest.str(),
        nearest_bound.str());
  }
};

/// Compares a and b pixel by pixel and face by face: every face with presence_min_px pixels in one
/// is present in the other, every face measurable in one is measurable in the other, each face's count
/// of pixels and of pixels with each flag agrees within the bounds, and so do the shares of pixels
/// with equal face IDs and equal flags.
inline ProjectionAgreement compareProjections(const scene::Projection& a, const scene::Projection& b,
                                              const AgreementBounds& bounds = {}) {
  ProjectionAgreement out;
  if (a.width != b.width || a.height != b.height || a.face_id.size() != b.face_id.size() ||
      a.flags.size() != a.face_id.size() || b.flags.size() != b.face_id.size()) {
    out.violations = fmt::format("sizes differ: {} × {} vs {} × {}", a.width, a.height, b.width, b.height);
    return out;
  }
  using Counts = std::array<std::size_t, kAgreementChannels.size()>;
  std::map<brep::FaceId, std::array<Counts, 2>> faces;  // ordered, so the report is stable
  auto add = [&](const scene::Projection& p, std::size_t k, std::size_t side) {
    if (p.face_id[k] == brep::kNoFace) return;
    Counts& c = faces[p.face_id[k]][side];
    ++c[0];
    for (std::size_t bit = 0; bit + 1 < c.size(); ++bit) c[bit + 1] += (p.flags[k] >> bit) & 1u;
  };
  out.pixels = a.face_id.size();
  for (std::size_t k = 0; k < out.pixels; ++k) {
    out.face_id_differ += a.face_id[k] != b.face_id[k] ? 1 : 0;
    out.flags_differ += a.flags[k] != b.flags[k] ? 1 : 0;
    add(a, k, 0);
    add(b, k, 1);
  }
  for (const auto& [face, counts] : faces) {
    for (std::size_t ch = 0; ch < kAgreementChannels.size(); ++ch) {
      FaceCountDiff d{face, ch, counts[0][ch], counts[1][ch], 0.0};
      d.bound = std::max(static_cast<double>(bounds.face_pixels_abs),
                         bounds.face_pixels_rel * static_cast<double>(std::max(d.a, d.b)));
      if (d.diff() > out.largest.diff()) out.largest = d;
      if (out.nearest_bound.bound == 0.0 || static_cast<double>(d.diff()) / d.bound >
                                                static_cast<double>(out.nearest_bound.diff()) / out.nearest_bound.bound)
        out.nearest_bound = d;
      const bool one_only = (d.a == 0) != (d.b == 0);
      if (ch == 0 && one_only && std::max(d.a, d.b) >= bounds.presence_min_px) {
        out.violations += fmt::format("{}: present in one only; ", d.str());
      } else if (ch == 1 && one_only) {
        out.violations += fmt::format("{}: measurable in one only; ", d.str());
      } else if (static_cast<double>(d.diff()) > d.bound) {
        out.violations += fmt::format("{}: beyond the bound; ", d.str());
      }
    }
  }
  if (out.faceIdShare() < bounds.face_id_share_min)
    out.violations += fmt::format("face IDs agree on {:.4f} % < {:.4f} %; ", 100.0 * out.faceIdShare(),
                                  100.0 * bounds.face_id_share_min);
  if (out.flagsShare() < bounds.flags_share_min)
    out.violations +=
        fmt::format("flags agree on {:.4f} % < {:.4f} %; ", 100.0 * out.flagsShare(), 100.0 * bounds.flags_share_min);
  return out;
}

}  // namespace facet::testing
