#pragma once
/// @file
/// The projection φ(B, T, L) of a B-Rep into an image, as a result: per pixel the front-most face and
/// its depth, and whether the sensor could measure it under the limits L. The gpu module computes it
/// (gpu::Projector, gpu::projectReference); change, recog and nbv read it.
///
/// Buffers are row-major, `width * height` entries, pixel (i, j) at index j * width + i:
/// - `face_id`: ID of the front-most front-facing face, `brep::kNoFace` (0xFFFFFFFF) where none;
/// - `depth_m`: depth along the optical axis (camera z) of that face, `+inf` where none;
/// - `flags`:   `kMeasurable` where the face is measurable under L, else the reasons it is not
///              (0 where there is no face).
/// Conventions (pixel centres, frames): see facet/sensor/camera.hpp.

#include <facet/brep/brep.hpp>

#include <cstdint>
#include <vector>

namespace facet::scene {

enum PixelFlag : std::uint8_t {
  kMeasurable = 1u << 0,    ///< the sensor measures this pixel
  kOutOfRange = 1u << 1,    ///< depth outside [range_min_m, range_max_m]
  kGrazing = 1u << 2,       ///< angle of incidence beyond incidence_max_rad
  kStereoShadow = 1u << 3,  ///< the right camera does not see this point
  kTooSmall = 1u << 4,      ///< the face has fewer than min_face_pixels measurable pixels
};

struct Projection {
  int width = 0;
  int height = 0;
  std::vector<brep::FaceId> face_id;
  std::vector<float> depth_m;
  std::vector<std::uint8_t> flags;
  /// Measurable pixels per face, indexed like brep.faces() (before the minimum-size rule).
  std::vector<std::uint32_t> face_pixels;
  /// Faces skipped because they could not be triangulated.
  std::size_t degenerate_faces = 0;

  std::size_t index(int i, int j) const {
    return static_cast<std::size_t>(j) * static_cast<std::size_t>(width) + static_cast<std::size_t>(i);
  }
  bool measurable(std::size_t k) const { return (flags[k] & kMeasurable) != 0; }
};

}  // namespace facet::scene
