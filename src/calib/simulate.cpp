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

HandEyeView renderView(const HandEyeObservations& setup, const Eigen::VectorXd& q_rad,
                       const Eigen::Isometry3d& T_flange_cam, const Eigen::Isometry3d& T_base_plate, bool stereo) {
  const Eigen::Isometry3d T_base_cam = robot::forwardKinematics(setup.robot, q_rad) * T_flange_cam;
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

namespace {

/// The plate lies flat on the table at this height in the base (10 mm thick), ...
constexpr double kPlateZ_m = 0.01;
/// ... turned about the vertical by this angle ± kPlateYawSpread_rad (uniform).
constexpr double kPlateYaw_rad = 0.3;
constexpr double kPlateYawSpread_rad = 0.2;
/// The viewing pose's optical axis must point at least this steeply down (z of the unit axis).
constexpr double kAxisDownMinZ = -0.3;
/// Random joint configurations tried per requested view before giving up.
constexpr long kTriesPerView = 20000;
/// Per-dot scatter of a corrupted view, as a fraction of outlier_shift_px.
constexpr double kOutlierScatter = 0.3;

// The simulation's random source. The normal distribution caches every second draw, so one object
// serves the whole simulation, in the same order of draws.
struct Random {
  explicit Random(std::uint64_t seed) : rng(seed) {}
  double uniform() { return unit(rng); }  // uniform in [−1, 1)
  Eigen::Vector2d gauss2() { return Eigen::Vector2d(gauss(rng), gauss(rng)); }

  std::mt19937_64 rng;
  std::uniform_real_distribution<double> unit{-1.0, 1.0};
  std::normal_distribution<double> gauss{0.0, 1.0};
};

// Throws facet::Error naming the bad parameter or an unsuitable robot.
void checkSimulationParams(const SimulationParams& params, const robot::RobotModel& robot) {
  if (params.num_views < 1) throw Error(fmt::format("simulation: num_views {} must be ≥ 1", params.num_views));
  if (!(params.noise_px >= 0.0)) throw Error(fmt::format("simulation: noise_px {} must be ≥ 0", params.noise_px));
  if (!(params.min_visible_fraction > 0.0 && params.min_visible_fraction <= 1.0))
    throw Error(fmt::format("simulation: min_visible_fraction {} must lie in (0, 1]", params.min_visible_fraction));
  if (!(params.outlier_fraction >= 0.0 && params.outlier_fraction <= 1.0))
    throw Error(fmt::format("simulation: outlier fraction {} must lie in [0, 1]", params.outlier_fraction));
  if (robot.joints.size() != 7)
    throw Error(fmt::format("simulation: needs a 7-joint arm, robot '{}' has {}", robot.name, robot.joints.size()));
  robot::validateRobotModel(robot);
}

// The plate on the table where the optical axis of the viewing pose q0 meets it.
Eigen::Isometry3d placePlate(const robot::RobotModel& robot, const Eigen::VectorXd& q0,
                             const Eigen::Isometry3d& T_flange_cam, Random& random) {
  const Eigen::Isometry3d T_base_cam0 = robot::forwardKinematics(robot, q0) * T_flange_cam;
  const Eigen::Vector3d c0 = T_base_cam0.translation();
  const Eigen::Vector3d axis0 = T_base_cam0.linear().col(2);
  if (!(axis0.z() < kAxisDownMinZ)) throw Error("simulation: viewing pose does not look down at the table");
  const double s = (kPlateZ_m - c0.z()) / axis0.z();
  Eigen::Isometry3d T_base_plate = Eigen::Isometry3d::Identity();
  T_base_plate.linear() =
      Eigen::AngleAxisd(kPlateYaw_rad + kPlateYawSpread_rad * random.uniform(), Eigen::Vector3d::UnitZ())
          .toRotationMatrix();
  T_base_plate.translation() = c0 + s * axis0;
  T_base_plate.translation().z() = kPlateZ_m;
  return T_base_plate;
}

// Every dot within range, incidence and the image margin of the left camera (and the right one
// when simulating stereo) at joint configuration q.
bool plateInView(const HandEyeObservations& setup, const SimulationParams& params,
                 const Eigen::Isometry3d& T_base_plate, const Eigen::VectorXd& q) {
  const Eigen::Isometry3d T_base_cam = robot::forwardKinematics(setup.robot, q) * params.T_flange_cam;
  const Eigen::Isometry3d T_cam_plate = T_base_cam.inverse() * T_base_plate;
  const Eigen::Isometry3d T_right_left = setup.camera.T_left_right.inverse();
  const Eigen::Vector3d n_cam = T_cam_plate.linear().col(2);
  auto inside = [&](const sensor::PinholeCamera& c, const Eigen::Vector3d& pc) {
    const auto uv = project(c, pc);
    return uv && uv->x() >= params.image_margin_px && uv->x() <= c.width - 1 - params.image_margin_px &&
           uv->y() >= params.image_margin_px && uv->y() <= c.height - 1 - params.image_margin_px;
  };
  const std::vector<Eigen::Vector3d> dots = plateDots(setup.plate);
  std::size_t in_left = 0, in_right = 0;
  for (const Eigen::Vector3d& p : dots) {
    const Eigen::Vector3d p_cam = T_cam_plate * p;
    const double range = p_cam.norm();
    if (range < params.range_min_m || range > params.range_max_m) return false;
    if (std::acos(std::clamp(-n_cam.dot(p_cam) / range, -1.0, 1.0)) > params.incidence_max_rad) return false;
    in_left += inside(setup.camera.left, p_cam) ? 1 : 0;
    in_right += !params.stereo || inside(setup.camera.right, T_right_left * p_cam) ? 1 : 0;
  }
  const double need = params.min_visible_fraction * static_cast<double>(dots.size());
  return static_cast<double>(std::min(in_left, in_right)) >= need - 1e-9;
}

// Marks the dots outside the image margin unseen (a plate cut by the border).
void markUnseen(const HandEyeObservations& setup, const SimulationParams& params, HandEyeView& view) {
  auto mark = [&](const std::vector<Eigen::Vector2d>& dots, const sensor::PinholeCamera& c, std::vector<bool>& seen) {
    seen.assign(dots.size(), true);
    for (std::size_t k = 0; k < dots.size(); ++k)
      seen[k] = dots[k].x() >= params.image_margin_px && dots[k].x() <= c.width - 1 - params.image_margin_px &&
                dots[k].y() >= params.image_margin_px && dots[k].y() <= c.height - 1 - params.image_margin_px;
    if (std::all_of(seen.begin(), seen.end(), [](bool b) { return b; })) seen.clear();
  };
  mark(view.dots_left_px, setup.camera.left, view.seen_left);
  if (!view.dots_right_px.empty()) mark(view.dots_right_px, setup.camera.right, view.seen_right);
}

// Noise-free views at random joint configurations around q0, within the joint limits and with the
// whole plate in view, until params.num_views are found.
void drawViews(HandEyeObservations& obs, const SimulationParams& params, const Eigen::VectorXd& q0,
               const Eigen::Isometry3d& T_base_plate, Random& random) {
  const long max_tries = kTriesPerView * params.num_views;
  long tries = 0;
  while (static_cast<int>(obs.views.size()) < params.num_views) {
    if (++tries > max_tries)
      throw Error(
          fmt::format("simulation: found only {} of {} joint configurations with the plate "
                      "in view",
                      obs.views.size(), params.num_views));
    Eigen::VectorXd q = q0;
    for (Eigen::Index i = 0; i < q.size(); ++i) q[i] += params.joint_spread_rad * random.uniform();
    bool within = true;
    for (std::size_t i = 0; i < obs.robot.joints.size(); ++i) {
      const double qi = q[static_cast<Eigen::Index>(i)];
      within = within && qi >= obs.robot.joints[i].q_min_rad && qi <= obs.robot.joints[i].q_max_rad;
    }
    if (!within || !plateInView(obs, params, T_base_plate, q)) continue;
    obs.views.push_back(renderView(obs, q, params.T_flange_cam, T_base_plate, params.stereo));
    if (params.min_visible_fraction < 1.0) markUnseen(obs, params, obs.views.back());
  }
}

// Gaussian noise of σ = noise_px on every dot.
void addNoise(std::vector<HandEyeView>& views, double noise_px, Random& random) {
  for (HandEyeView& view : views) {
    for (auto& d : view.dots_left_px) d += noise_px * random.gauss2();
    for (auto& d : view.dots_right_px) d += noise_px * random.gauss2();
  }
}

// Shifts the dots of round(outlier_fraction × num_views) random views (see SimulationParams);
// returns their indices, sorted.
std::vector<int> corruptViews(std::vector<HandEyeView>& views, const SimulationParams& params, Random& random) {
  const int n_bad = static_cast<int>(std::lround(params.outlier_fraction * static_cast<double>(params.num_views)));
  std::vector<int> order(views.size());
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), random.rng);
  std::vector<int> corrupted;
  for (int k = 0; k < n_bad; ++k) {
    const int v = order[static_cast<std::size_t>(k)];
    corrupted.push_back(v);
    const double ang = std::numbers::pi * random.uniform();
    const Eigen::Vector2d shift = params.outlier_shift_px * Eigen::Vector2d(std::cos(ang), std::sin(ang));
    HandEyeView& view = views[static_cast<std::size_t>(v)];
    for (auto& d : view.dots_left_px) d += shift + kOutlierScatter * params.outlier_shift_px * random.gauss2();
    for (auto& d : view.dots_right_px) d += shift + kOutlierScatter * params.outlier_shift_px * random.gauss2();
  }
  std::sort(corrupted.begin(), corrupted.end());
  return corrupted;
}

}  // namespace

HandEyeObservations simulateObservations(const SimulationParams& params, const robot::RobotModel& robot,
                                         const sensor::StereoCamera& camera, const DotPlate& plate) {
  checkSimulationParams(params, robot);
  HandEyeObservations obs;
  obs.robot = robot;
  obs.camera = camera;
  obs.plate = plate;
  validatePlate(plate);  // before any random draw
  Random random(params.seed);
  const Eigen::VectorXd q0 = viewingPose();
  const Eigen::Isometry3d T_base_plate = placePlate(robot, q0, params.T_flange_cam, random);
  drawViews(obs, params, q0, T_base_plate, random);
  addNoise(obs.views, params.noise_px, random);
  HandEyeGroundTruth truth;
  truth.T_flange_cam = params.T_flange_cam;
  truth.T_base_plate = T_base_plate;
  truth.corrupted_views = corruptViews(obs.views, params, random);
  obs.ground_truth = truth;
  return obs;
}

SimulationParams imageSetSimulation(int num_views, std::uint64_t seed, double min_visible_fraction) {
  SimulationParams sp;
  sp.num_views = num_views;
  sp.seed = seed;
  sp.noise_px = 0.0;
  sp.stereo = true;
  sp.min_visible_fraction = min_visible_fraction;
  sp.image_margin_px = 2.0;
  return sp;
}

std::vector<ViewImages> renderObservationImages(const HandEyeObservations& obs, const PlateImageParams& base) {
  if (!obs.ground_truth) throw Error("plate images: the observations carry no ground truth to render from");
  constexpr int kGlareEvery = 5;
  std::vector<ViewImages> out;
  const Eigen::Isometry3d T_right_left = obs.camera.T_left_right.inverse();
  for (std::size_t v = 0; v < obs.views.size(); ++v) {
    const HandEyeView& view = obs.views[v];
    const Eigen::Isometry3d T_cam_plate =
        (robot::forwardKinematics(obs.robot, view.q_rad) * obs.ground_truth->T_flange_cam).inverse() *
        obs.ground_truth->T_base_plate;
    PlateImageParams p = base;
    p.seed = base.seed * 1000003u + v;
    p.blur_sigma_px = 0.6 + 0.5 * static_cast<double>((v * 7) % 11) / 10.0;
    auto render = [&](const sensor::PinholeCamera& cam, const Eigen::Isometry3d& T) {
      PlateImageParams pc = p;
      if (v % kGlareEvery == kGlareEvery - 1) {
        pc.glare = true;
        const auto uv = project(cam, T.translation());
        if (uv) pc.glare_px = *uv;
      }
      return renderPlateImage(cam, {T}, obs.plate, pc);
    };
    ViewImages images;
    images.left = render(obs.camera.left, T_cam_plate);
    if (!view.dots_right_px.empty()) {
      p.seed += 500009u;
      images.right = render(obs.camera.right, T_right_left * T_cam_plate);
    }
    out.push_back(std::move(images));
  }
  return out;
}

}  // namespace facet::calib
