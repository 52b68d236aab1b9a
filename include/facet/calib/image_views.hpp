#pragma once
/// @file
/// From a folder of plate images and the robot's joint angles to hand-eye observations: the chain a
/// user with an N10 on an LWR runs (`facet calibrate --images DIR --joints FILE`).
///
/// Joint file: one line per robot pose, `name q1 … q7` in radians, `#` starts a comment. The pose's
/// images are DIR/name.left.png and DIR/name.right.png (the right one optional), or DIR/name.png
/// (left camera only). Any 8-bit PNG; colour is turned grey.

#include "facet/calib/hand_eye.hpp"
#include "facet/calib/plate_image.hpp"

#include <Eigen/Core>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace facet::calib {

/// One robot pose of an image set.
struct ImageView {
  std::string name;
  Eigen::VectorXd q_rad;
  std::filesystem::path left;
  std::filesystem::path right;  ///< empty: left camera only
};

/// Reads the joint file and finds each pose's images in `dir`. Throws facet::Error (kInvalidFile)
/// naming the file and line of a bad line, a name given twice, or a pose without a left image.
std::vector<ImageView> loadImageViews(const std::filesystem::path& dir, const std::filesystem::path& joints_file);

/// What became of one image.
struct ImageOutcome {
  std::string view;    ///< the pose's name
  std::string camera;  ///< "left" or "right"
  std::filesystem::path path;
  GreyImage image;  ///< as read (empty when unreadable)
  PlateDetection detection;
  std::string error;  ///< the file could not be read: why (detection then holds kNoPlate)
  bool used = false;  ///< its dots went into the observations
};

struct ImageObservations {
  HandEyeObservations observations;     ///< the views whose left image was detected
  std::vector<std::string> view_names;  ///< of observations.views, in order
  std::vector<ImageOutcome> images;     ///< every image, in the joint file's order
};

struct ImageViewsParams {
  PlateDetectionParams detection;
  std::size_t min_views = 3;  ///< fewer poses with a detected left image: refused
  bool keep_images = false;   ///< keep each ImageOutcome::image (for drawing the report)
};

/// Detects the plate in every image. A pose is kept when its left image is detected (the plate pose
/// comes from it); its right image adds dots where detected. `setup` gives robot, camera and plate
/// (its views are ignored). Throws facet::Error listing the rejected images when fewer than
/// params.min_views poses remain, or naming a pose whose joints do not fit the robot.
ImageObservations observationsFromImages(const std::vector<ImageView>& views, const HandEyeObservations& setup,
                                         const ImageViewsParams& params = {});

/// The hand-eye view of one pose from its detections: nullopt unless the left image's plate was found
/// (the plate pose starts from it); the right one's dots join where found.
std::optional<HandEyeView> viewFromDetections(const Eigen::VectorXd& q_rad, const PlateDetection& left,
                                              const PlateDetection* right);

/// RMS in pixels of view v's seen dots (left camera, or right with `right`) against their
/// reprojection through the calibrated chain base → flange → camera; NaN where the view has no
/// such dots.
double reprojectionRmsPx(const HandEyeObservations& obs, const HandEyeResult& result, std::size_t v, bool right);

}  // namespace facet::calib
