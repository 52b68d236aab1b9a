// Plate images + joint angles → hand-eye observations (image_views.hpp).
#include "facet/calib/image_views.hpp"
#include "facet/robot/kinematics.hpp"
#include "facet/core/error.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

namespace facet::calib {

std::vector<ImageView> loadImageViews(const std::filesystem::path& dir, const std::filesystem::path& joints_file) {
  std::ifstream in(joints_file);
  if (!in) throw Error(fmt::format("joints: cannot open '{}'", joints_file.string()), ErrorCode::kInvalidFile);
  if (!std::filesystem::is_directory(dir))
    throw Error(fmt::format("images: '{}' is not a folder", dir.string()), ErrorCode::kInvalidFile);
  std::vector<ImageView> views;
  std::set<std::string> names;
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    std::istringstream fields(line);
    ImageView v;
    if (!(fields >> v.name)) continue;
    const std::string where = fmt::format("joints '{}', line {}", joints_file.string(), line_no);
    std::vector<double> q;
    std::string token;
    while (fields >> token) {
      std::size_t used = 0;
      double value = 0.0;
      try {
        value = std::stod(token, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != token.size() || !std::isfinite(value))
        throw Error(fmt::format("{}: '{}' is not a joint angle in radians", where, token), ErrorCode::kInvalidFile);
      q.push_back(value);
    }
    if (q.empty())
      throw Error(fmt::format("{}: pose '{}' has no joint angles", where, v.name), ErrorCode::kInvalidFile);
    if (!names.insert(v.name).second)
      throw Error(fmt::format("{}: pose '{}' given twice", where, v.name), ErrorCode::kInvalidFile);
    v.q_rad = Eigen::Map<const Eigen::VectorXd>(q.data(), static_cast<Eigen::Index>(q.size()));
    const std::filesystem::path left = dir / (v.name + ".left.png"), single = dir / (v.name + ".png");
    if (std::filesystem::exists(left)) {
      v.left = left;
      if (const auto right = dir / (v.name + ".right.png"); std::filesystem::exists(right)) v.right = right;
    } else if (std::filesystem::exists(single)) {
      v.left = single;
    } else {
      throw Error(fmt::format("{}: pose '{}' has no image ({} or {})", where, v.name, left.string(), single.string()),
                  ErrorCode::kInvalidFile);
    }
    views.push_back(std::move(v));
  }
  if (views.empty())
    throw Error(fmt::format("joints '{}': no poses in the file", joints_file.string()), ErrorCode::kInvalidFile);
  return views;
}

namespace {

ImageOutcome detectOne(const std::string& view, const char* camera, const std::filesystem::path& path,
                       const DotPlate& plate, const ImageViewsParams& params) {
  ImageOutcome out;
  out.view = view;
  out.camera = camera;
  out.path = path;
  try {
    out.image = loadGreyPng(path);
  } catch (const Error& e) {
    out.error = e.what();
    out.detection.message = fmt::format("unreadable: {}", e.what());
    return out;
  }
  out.detection = detectPlate(out.image, plate, params.detection);
  if (!params.keep_images) out.image = GreyImage{};
  return out;
}

}  // namespace

std::optional<HandEyeView> viewFromDetections(const Eigen::VectorXd& q_rad, const PlateDetection& left,
                                              const PlateDetection* right) {
  if (!left.ok()) return std::nullopt;
  HandEyeView view;
  view.q_rad = q_rad;
  view.dots_left_px = left.dots_px;
  view.seen_left = left.seen;
  if (right != nullptr && right->ok()) {
    view.dots_right_px = right->dots_px;
    view.seen_right = right->seen;
  }
  return view;
}

ImageObservations observationsFromImages(const std::vector<ImageView>& views, const HandEyeObservations& setup,
                                         const ImageViewsParams& params) {
  validatePlate(setup.plate);
  ImageObservations out;
  out.observations = setup;
  out.observations.views.clear();
  out.observations.ground_truth.reset();
  for (const ImageView& v : views) {
    robot::checkJointLimits(setup.robot, v.q_rad, fmt::format("pose '{}'", v.name));
    ImageOutcome left = detectOne(v.name, "left", v.left, setup.plate, params);
    std::optional<ImageOutcome> right;
    if (!v.right.empty()) right = detectOne(v.name, "right", v.right, setup.plate, params);
    if (auto hv = viewFromDetections(v.q_rad, left.detection, right ? &right->detection : nullptr)) {
      left.used = true;
      if (right) right->used = !hv->dots_right_px.empty();
      out.observations.views.push_back(std::move(*hv));
      out.view_names.push_back(v.name);
    }
    out.images.push_back(std::move(left));
    if (right) out.images.push_back(std::move(*right));
  }
  if (out.observations.views.size() < params.min_views) {
    std::string why;
    for (const ImageOutcome& o : out.images)
      if (!o.detection.ok()) why += fmt::format("\n  {} ({}): {}", o.path.string(), o.camera, o.detection.message);
    throw Error(
        fmt::format("calibrate: the plate was found in the left image of {} of {} poses, at least {} needed; "
                    "rejected:{}",
                    out.observations.views.size(), views.size(), params.min_views, why.empty() ? " none" : why));
  }
  return out;
}

double reprojectionRmsPx(const HandEyeObservations& obs, const HandEyeResult& result, std::size_t v, bool right) {
  const HandEyeView& view = obs.views.at(v);
  const std::vector<Eigen::Vector2d>& dots = right ? view.dots_right_px : view.dots_left_px;
  const std::vector<bool>& seen = right ? view.seen_right : view.seen_left;
  if (dots.empty()) return std::numeric_limits<double>::quiet_NaN();
  Eigen::VectorXd q = view.q_rad;
  if (result.joint_offsets_rad.size() == q.size()) q += result.joint_offsets_rad;
  Eigen::Isometry3d T_cam_plate =
      (robot::forwardKinematics(obs.robot, q) * result.T_flange_cam).inverse() * result.T_base_plate;
  if (right) T_cam_plate = obs.camera.T_left_right.inverse() * T_cam_plate;
  const sensor::PinholeCamera& cam = right ? obs.camera.right : obs.camera.left;
  const std::vector<Eigen::Vector3d> p_plate = plateDots(obs.plate);
  double ss = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < dots.size(); ++k) {
    if (!dotSeen(seen, k)) continue;
    const auto uv = project(cam, T_cam_plate * p_plate[k]);
    ss += uv ? (*uv - dots[k]).squaredNorm() : static_cast<double>(cam.width) * cam.width;
    ++n;
  }
  return n > 0 ? std::sqrt(ss / n) : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace facet::calib
