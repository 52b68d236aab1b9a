#include "facet/calib/hand_eye_sim.hpp"
#include "facet/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <random>

namespace facet::calib {

namespace {

// A pose of the LWR 4 that holds the flange about 0.6 m above the table, tool axis pointing down
// and slightly forward; simulated views scatter around it.
Eigen::VectorXd viewingPose() {
  Eigen::VectorXd q(7);
  q << 0.0, -0.1, 0.0, 1.55, 0.0, -1.2, 0.0;
  return q;
}

}  // namespace

Eigen::Isometry3d nominalFlangeCam() {
  constexpr double kDeg = std::numbers::pi / 180.0;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = (Eigen::AngleAxisd(90.0 * kDeg, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(-8.0 * kDeg, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  X.translation() = Eigen::Vector3d(0.070, 0.0, 0.045);
  return X;
}

HandEyeView renderView(const HandEyeObservations& setup, const Eigen::VectorXd& q_rad,
                       const Eigen::Isometry3d& T_flange_cam, const Eigen::Isometry3d& T_base_plate,
                       bool stereo) {
  const Eigen::Isometry3d T_base_cam = forwardKinematics(setup.robot, q_rad) * T_flange_cam;
  const Eigen::Isometry3d T_cam_plate = T_base_cam.inverse() * T_base_plate;
  const Eigen::Isometry3d T_right_left = setup.camera.T_left_right.inverse();
  HandEyeView view;
  view.q_rad = q_rad;
  for (const Eigen::Vector3d& p : plateDots(setup.plate)) {
    const Eigen::Vector3d p_cam = T_cam_plate * p;
    const auto uv = project(setup.camera.left, p_cam);
    if (!uv) throw Error("simulation: a plate dot is behind the left camera");
    view.dots_left_px.push_back(*uv);
    if (stereo) {
      const auto uv_r = project(setup.camera.right, T_right_left * p_cam);
      if (!uv_r) throw Error("simulation: a plate dot is behind the right camera");
      view.dots_right_px.push_back(*uv_r);
    }
  }
  return view;
}

HandEyeObservations simulateObservations(const SimulationParams& params, const RobotModel& robot,
                                         const sensor::StereoCamera& camera, const DotPlate& plate) {
  if (params.num_views < 1)
    throw Error(fmt::format("simulation: num_views {} must be ≥ 1", params.num_views));
  if (!(params.noise_px >= 0.0))
    throw Error(fmt::format("simulation: noise_px {} must be ≥ 0", params.noise_px));
  if (!(params.outlier_fraction >= 0.0 && params.outlier_fraction <= 1.0))
    throw Error(fmt::format("simulation: outlier fraction {} must lie in [0, 1]",
                            params.outlier_fraction));
  if (robot.joints.size() != 7)
    throw Error(fmt::format("simulation: needs a 7-joint arm, robot '{}' has {}", robot.name,
                            robot.joints.size()));
  validateRobotModel(robot);

  HandEyeObservations obs;
  obs.robot = robot;
  obs.camera = camera;
  obs.plate = plate;
  const std::vector<Eigen::Vector3d> p_plate = plateDots(plate);
  std::mt19937_64 rng(params.seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);

  // The plate lies flat on the table (z = 0.01 m in the base, 10 mm thick) where the optical axis
  // of the viewing pose meets it, turned about the vertical.
  const Eigen::VectorXd q0 = viewingPose();
  const Eigen::Isometry3d T_base_cam0 = forwardKinematics(robot, q0) * params.T_flange_cam;
  const Eigen::Vector3d c0 = T_base_cam0.translation();
  const Eigen::Vector3d axis0 = T_base_cam0.linear().col(2);
  if (!(axis0.z() < -0.3)) throw Error("simulation: viewing pose does not look down at the table");
  const double plate_z_m = 0.01;
  const double s = (plate_z_m - c0.z()) / axis0.z();
  Eigen::Isometry3d T_base_plate = Eigen::Isometry3d::Identity();
  T_base_plate.linear() =
      Eigen::AngleAxisd(0.3 + 0.2 * unit(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T_base_plate.translation() = c0 + s * axis0;
  T_base_plate.translation().z() = plate_z_m;

  auto inView = [&](const Eigen::VectorXd& q) {
    const Eigen::Isometry3d T_base_cam = forwardKinematics(robot, q) * params.T_flange_cam;
    const Eigen::Isometry3d T_cam_plate = T_base_cam.inverse() * T_base_plate;
    const Eigen::Isometry3d T_right_left = camera.T_left_right.inverse();
    const Eigen::Vector3d n_cam = T_cam_plate.linear().col(2);
    for (const Eigen::Vector3d& p : p_plate) {
      const Eigen::Vector3d p_cam = T_cam_plate * p;
      const double range = p_cam.norm();
      if (range < params.range_min_m || range > params.range_max_m) return false;
      if (std::acos(std::clamp(-n_cam.dot(p_cam) / range, -1.0, 1.0)) > params.incidence_max_rad)
        return false;
      auto inside = [&](const sensor::PinholeCamera& c, const Eigen::Vector3d& pc) {
        const auto uv = project(c, pc);
        return uv && uv->x() >= params.image_margin_px &&
               uv->x() <= c.width - 1 - params.image_margin_px &&
               uv->y() >= params.image_margin_px &&
               uv->y() <= c.height - 1 - params.image_margin_px;
      };
      if (!inside(camera.left, p_cam)) return false;
      if (params.stereo && !inside(camera.right, T_right_left * p_cam)) return false;
    }
    return true;
  };

  const long max_tries = 20000L * params.num_views;
  long tries = 0;
  while (static_cast<int>(obs.views.size()) < params.num_views) {
    if (++tries > max_tries)
      throw Error(fmt::format("simulation: found only {} of {} joint configurations with the plate "
                              "in view", obs.views.size(), params.num_views));
    Eigen::VectorXd q = q0;
    for (Eigen::Index i = 0; i < q.size(); ++i) q[i] += params.joint_spread_rad * unit(rng);
    bool within = true;
    for (std::size_t i = 0; i < robot.joints.size(); ++i) {
      const double qi = q[static_cast<Eigen::Index>(i)];
      within = within && qi >= robot.joints[i].q_min_rad && qi <= robot.joints[i].q_max_rad;
    }
    if (!within || !inView(q)) continue;
    obs.views.push_back(renderView(obs, q, params.T_flange_cam, T_base_plate, params.stereo));
  }

  for (HandEyeView& view : obs.views) {
    for (auto& d : view.dots_left_px) d += params.noise_px * Eigen::Vector2d(gauss(rng), gauss(rng));
    for (auto& d : view.dots_right_px) d += params.noise_px * Eigen::Vector2d(gauss(rng), gauss(rng));
  }

  HandEyeGroundTruth truth;
  truth.T_flange_cam = params.T_flange_cam;
  truth.T_base_plate = T_base_plate;
  const int n_bad =
      static_cast<int>(std::lround(params.outlier_fraction * static_cast<double>(params.num_views)));
  std::vector<int> order(obs.views.size());
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  for (int k = 0; k < n_bad; ++k) {
    const int v = order[static_cast<std::size_t>(k)];
    truth.corrupted_views.push_back(v);
    const double ang = std::numbers::pi * unit(rng);
    const Eigen::Vector2d shift = params.outlier_shift_px * Eigen::Vector2d(std::cos(ang), std::sin(ang));
    HandEyeView& view = obs.views[static_cast<std::size_t>(v)];
    for (auto& d : view.dots_left_px)
      d += shift + 0.3 * params.outlier_shift_px * Eigen::Vector2d(gauss(rng), gauss(rng));
    for (auto& d : view.dots_right_px)
      d += shift + 0.3 * params.outlier_shift_px * Eigen::Vector2d(gauss(rng), gauss(rng));
  }
  std::sort(truth.corrupted_views.begin(), truth.corrupted_views.end());
  obs.ground_truth = truth;
  return obs;
}

}  // namespace facet::calib
