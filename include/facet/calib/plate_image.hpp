#pragma once
/// @file
/// The dot plate in a grey image: detection (which dot is where, to a fraction of a pixel, also when
/// only part of the plate is in view) and rendering (the plate seen by a pinhole camera with blur,
/// noise, vignetting and glare, for tests and `facet calibrate --simulate N --render DIR`).
///
/// Detection, in steps: dark blobs under a local-mean threshold (OpenCV); a grid grown from the
/// blob with the most grid-like neighbourhood, one pitch at a time, then closed over the plate by
/// the grid-to-image homography; the coded markers told from the plain dots by their area per grid
/// cell; the plate's identity (which grid position is which dot, under the 4 turns and the 4
/// mirrored ones) from the code; sub-pixel centres as darkness-weighted centroids over a plane fit
/// of the local background, corrected for the perspective shift of a disc's centroid. A mirrored
/// match, a second plate, or a code that matches nowhere or twice rejects the image by name.

#include "facet/calib/hand_eye.hpp"
#include "facet/sensor/camera.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace facet::calib {

/// 8-bit grey image, row-major.
struct GreyImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;
};

/// Any 8-bit PNG, converted to grey (mean of R, G, B). Throws facet::Error (kInvalidFile) naming the
/// file when it is missing, empty or not a PNG.
GreyImage loadGreyPng(const std::filesystem::path& path);
void saveGreyPng(const GreyImage& image, const std::filesystem::path& path);

struct PlateDetectionParams {
  int threshold_block_px = 61;     ///< local-mean window of the threshold (odd)
  double threshold_offset = 12.0;  ///< a blob pixel is this many grey levels below the local mean
  double min_blob_area_px = 5.0;
  double max_blob_area_px = 6000.0;
  double min_blob_fill = 0.45;        ///< blob area / bounding-box area (a disc seen at any angle)
  double grid_tolerance = 0.3;        ///< a dot is accepted this share of the pitch from its prediction
  double max_grid_residual_px = 1.0;  ///< dots farther from the plate-to-image homography are dropped
  double min_seen_fraction = 0.25;    ///< fewer of the plate's dots found: rejected (kTooFewDots)
  int saturation_grey = 250;          ///< a dot whose window reaches this is dropped (glare)
};

enum class PlateRejection {
  kNone,           ///< detected
  kNoPlate,        ///< no grid of dots in the image
  kTooFewDots,     ///< a grid, but fewer dots than min_seen_fraction of the plate
  kNotIdentified,  ///< the code matches no position of the plate, or two equally well
  kMirrored,       ///< the code matches only mirrored: a flipped image or a plate seen from behind
  kSeveralPlates,  ///< more than one grid carries the plate's code
};

/// "none", "no plate", "too few dots", "not identified", "mirrored plate", "several plates".
const char* rejectionName(PlateRejection r);

struct PlateDetection {
  PlateRejection rejection = PlateRejection::kNoPlate;
  std::string message;                   ///< why not, in words (empty when detected)
  std::vector<Eigen::Vector2d> dots_px;  ///< one entry per plate dot (plate order); unseen: NaN
  std::vector<bool> seen;
  int num_seen = 0;
  int num_blobs = 0;         ///< dark blobs that passed the shape tests
  int num_dropped = 0;       ///< grid dots dropped (saturated, off the homography, cut by the border)
  int code_mismatches = 0;   ///< markers read differently from the plate's code
  int identity_margin = 0;   ///< how much worse the next placement of the grid on the plate fits
                             ///< (markers wrong + dots off the plate): how sure the identity is
  double grid_rms_px = 0.0;  ///< seen dots against the plate-to-image homography
  Eigen::Matrix3d H_image_plate = Eigen::Matrix3d::Identity();  ///< plate (x, y) in m → pixels

  bool ok() const { return rejection == PlateRejection::kNone; }
};

/// Finds `plate` in `image`. Never throws on image content (a failure is a rejection); throws
/// facet::Error on a plate without a code, bad parameters or an empty image.
PlateDetection detectPlate(const GreyImage& image, const DotPlate& plate, const PlateDetectionParams& params = {});

/// Grey levels, the optics and the sensor of a rendered image.
struct PlateImageParams {
  double plate_grey = 205.0;
  double dot_grey = 35.0;
  double background_grey = 95.0;  ///< with a smooth texture of ± 25 and a few dark discs of clutter
  double blur_sigma_px = 0.8;     ///< Gaussian point spread
  double noise_sigma = 1.5;       ///< read noise, grey levels (plus shot noise of 0.05 · level)
  double vignetting = 0.25;       ///< brightness falls by this share at the image corners
  bool glare = false;             ///< a saturating highlight on the plate
  Eigen::Vector2d glare_px = Eigen::Vector2d::Zero();  ///< its centre (pixels)
  double glare_radius_px = 35.0;
  bool mirror = false;  ///< flip the image left to right (a mirrored plate)
  int supersample = 6;  ///< samples per pixel side where a pixel straddles an edge
  std::uint64_t seed = 1;
};

/// The plate(s) at T_cam_plate in front of `camera` (each plate face-on towards the camera side of
/// its +z). Throws facet::Error on bad parameters.
GreyImage renderPlateImage(const sensor::PinholeCamera& camera, const std::vector<Eigen::Isometry3d>& T_cam_plates,
                           const DotPlate& plate, const PlateImageParams& params = {});

/// The image in colour with the detection drawn over it (seen dots circled, markers in another
/// colour, dot 0 and the plate's x axis marked), RGB 3 bytes per pixel, for the report page.
std::vector<std::uint8_t> drawDetection(const GreyImage& image, const PlateDetection& detection, const DotPlate& plate);

}  // namespace facet::calib
