#pragma once
/// @file
/// JSON files of the hand-eye module (format in docs/calibration.md). Poses are 4 × 4 row-major
/// arrays in metres. All calls throw facet::Error naming the file and the field on bad input, with
/// code ErrorCode::kInvalidFile.

#include "facet/calib/hand_eye.hpp"

#include <limits>
#include <string>
#include <vector>

namespace facet::calib {

DotPlate loadPlate(const std::string& path);
void savePlate(const DotPlate& plate, const std::string& path);

HandEyeObservations loadObservations(const std::string& path);
/// The same from the text of such a file; `context` (e.g. where the text came from) starts every error.
HandEyeObservations parseObservations(const std::string& json_text, const std::string& context);
void saveObservations(const HandEyeObservations& obs, const std::string& path);
/// The document saveObservations writes.
std::string toJson(const HandEyeObservations& obs);

/// One image of a calibration from images, as the result file records it.
struct ImageResidual {
  std::string view;    ///< pose name
  std::string camera;  ///< "left" / "right"
  std::string file;
  bool detected = false;
  bool used = false;      ///< its dots went into the calibration
  std::string rejection;  ///< rejectionName(...), "none" when detected
  std::string message;
  int dots_seen = 0;
  double grid_rms_px = 0.0;  ///< dots against the plate's homography in the image
  double reprojection_rms_px = std::numeric_limits<double>::quiet_NaN();  ///< through the calibrated chain
};

/// Writes calib/hand_eye.json: X, its 1-σ bounds and covariance, the plate pose, RMS per view,
/// outlier views. `params` are recorded beside them; `images` (a calibration from images) as
/// "images", one entry per image (NaN residuals as null).
void saveHandEyeResult(const HandEyeResult& result, const HandEyeParams& params, const std::string& path,
                       const std::vector<ImageResidual>& images = {});

/// The document saveHandEyeResult writes.
std::string toJson(const HandEyeResult& result, const HandEyeParams& params,
                   const std::vector<ImageResidual>& images = {});

}  // namespace facet::calib
