// The robot's reported camera pose beside the true one: DH table perturbed once per run, encoder
// noise per view, X from a hand-eye calibration on simulated dots.
#include "facet/sim/pose_error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "core/file_error.hpp"
#include "core/json_util.hpp"
#include "facet/calib/hand_eye_sim.hpp"
#include "facet/core/error.hpp"
#include "sim/pose_error_json.hpp"

namespace facet::sim {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Streams of the run's seed, so the DH draws do not shift when the calibration's change.
constexpr std::uint64_t kDhStream = 0x7E1Full;
constexpr std::uint64_t kHandEyeStream = 0xCA1Bull;
constexpr std::uint64_t kHandEyeJointStream = 0xE9C0ull;

std::uint64_t stream(std::uint64_t seed, std::uint64_t s) {
  std::uint64_t x = seed * 0x9E3779B97F4A7C15ull ^ (s + 0x632BE59BD9B4E019ull);
  x ^= x >> 29;
  return x * 0xBF58476D1CE4E5B9ull;
}

// Encoder reading of q: Gaussian per joint, kept inside the limits (the controller never reports
// an angle beyond them).
Eigen::VectorXd readEncoders(const robot::RobotModel& robot, const Eigen::VectorXd& q_rad, double sigma_rad,
                             std::mt19937_64& rng) {
  Eigen::VectorXd q = q_rad;
  if (sigma_rad <= 0) return q;
  std::normal_distribution<double> n(0.0, sigma_rad);
  for (Eigen::Index k = 0; k < q.size(); ++k) {
    const auto& j = robot.joints[static_cast<std::size_t>(k)];
    q(k) = std::clamp(q(k) + n(rng), j.q_min_rad, j.q_max_rad);
  }
  return q;
}

}  // namespace

std::string_view poseErrorLevelName(PoseErrorLevel level) { return level == PoseErrorLevel::kRobot ? "robot" : "none"; }

PoseErrorLevel parsePoseErrorLevel(const std::string& name, const std::string& context) {
  for (const auto level : {PoseErrorLevel::kNone, PoseErrorLevel::kRobot}) {
    if (name == poseErrorLevelName(level)) return level;
  }
  throw Error(fmt::format("{}: pose error level '{}' is not one of none, robot", context, name),
              ErrorCode::kInvalidArgument);
}

PoseErrorParams PoseErrorParams::none() { return {}; }

PoseErrorParams PoseErrorParams::robot() {
  PoseErrorParams p;
  p.level = PoseErrorLevel::kRobot;
  p.joint_sigma_deg = 0.02;
  p.dh_length_sigma_m = 0.0005;
  p.dh_angle_sigma_deg = 0.05;
  p.calibrate_hand_eye = true;
  return p;
}

PoseErrorParams PoseErrorParams::forLevel(PoseErrorLevel level) {
  return level == PoseErrorLevel::kRobot ? robot() : none();
}

bool PoseErrorParams::exact() const {
  const bool no_noise = scale == 0 || (joint_sigma_deg == 0 && dh_length_sigma_m == 0 && dh_angle_sigma_deg == 0);
  return no_noise && !calibrate_hand_eye;
}

void PoseErrorParams::check() const {
  auto nonneg = [](double v, const char* name) {
    if (!(std::isfinite(v) && v >= 0)) throw Error(fmt::format("pose_error: {} = {} must be finite and >= 0", name, v));
  };
  nonneg(scale, "scale");
  nonneg(joint_sigma_deg, "joint_sigma_deg");
  nonneg(dh_length_sigma_m, "dh_length_sigma_m");
  nonneg(dh_angle_sigma_deg, "dh_angle_sigma_deg");
  nonneg(hand_eye_dot_sigma_px, "hand_eye_dot_sigma_px");
  if (calibrate_hand_eye && hand_eye_views < 3)
    throw Error(
        fmt::format("pose_error: hand_eye_views = {} must be >= 3 (AX = XB needs three poses)", hand_eye_views));
}

void PoseErrorStats::add(const Eigen::Isometry3d& T_true, const Eigen::Isometry3d& T) {
  const double t = calib::translationErrorMm(T_true, T), r = calib::rotationErrorDeg(T_true, T);
  ++views;
  translation_sum_mm += t;
  rotation_sum_deg += r;
  translation_max_mm = std::max(translation_max_mm, t);
  rotation_max_deg = std::max(rotation_max_deg, r);
}

double PoseErrorStats::meanTranslation_mm() const {
  return views ? translation_sum_mm / static_cast<double>(views) : 0.0;
}
double PoseErrorStats::meanRotation_deg() const { return views ? rotation_sum_deg / static_cast<double>(views) : 0.0; }

PoseErrorStats& PoseErrorStats::operator+=(const PoseErrorStats& o) {
  views += o.views;
  translation_sum_mm += o.translation_sum_mm;
  rotation_sum_deg += o.rotation_sum_deg;
  translation_max_mm = std::max(translation_max_mm, o.translation_max_mm);
  rotation_max_deg = std::max(rotation_max_deg, o.rotation_max_deg);
  return *this;
}

double PoseErrorSummary::meanHandEyeTranslation_mm() const {
  return runs ? hand_eye_translation_sum_mm / static_cast<double>(runs) : 0.0;
}
double PoseErrorSummary::meanHandEyeRotation_deg() const {
  return runs ? hand_eye_rotation_sum_deg / static_cast<double>(runs) : 0.0;
}

PoseErrorSummary& PoseErrorSummary::operator+=(const PoseErrorSummary& o) {
  if (runs == 0 && reported.views == 0)
    level = o.level;
  else if (o.level != level && (o.runs > 0 || o.reported.views > 0))
    level = "mixed";
  reported += o.reported;
  integrated += o.integrated;
  runs += o.runs;
  hand_eye_translation_sum_mm += o.hand_eye_translation_sum_mm;
  hand_eye_rotation_sum_deg += o.hand_eye_rotation_sum_deg;
  return *this;
}

std::string describePoseError(const PoseErrorSummary& e) {
  const PoseErrorStats& r = e.reported;
  std::string s =
      fmt::format("pose error {}: mean {:.2f} mm {:.3f} deg, max {:.2f} mm {:.3f} deg over {} views", e.level,
                  r.meanTranslation_mm(), r.meanRotation_deg(), r.translation_max_mm, r.rotation_max_deg, r.views);
  if (e.runs > 0)
    s += fmt::format("; calibrated X off by {:.2f} mm {:.3f} deg", e.meanHandEyeTranslation_mm(),
                     e.meanHandEyeRotation_deg());
  if (const PoseErrorStats& i = e.integrated; i.views > 0) {
    s += fmt::format("; integrated at (after registration) mean {:.2f} mm {:.3f} deg, max {:.2f} mm {:.3f} deg",
                     i.meanTranslation_mm(), i.meanRotation_deg(), i.translation_max_mm, i.rotation_max_deg);
  }
  return s;
}

PoseErrorModel::PoseErrorModel(const robot::RobotModel& robot, const Eigen::Isometry3d& T_flange_cam,
                               const PoseErrorParams& params, std::uint64_t seed)
    : params_(params), true_robot_(robot), reported_robot_(robot), true_X_(T_flange_cam), reported_X_(T_flange_cam) {
  params_.check();
  robot::validateRobotModel(robot);
  const double s = params_.scale;
  std::mt19937_64 dh_rng(stream(seed, kDhStream));
  std::normal_distribution<double> length(0.0, 1.0), angle(0.0, 1.0);
  for (auto& j : reported_robot_.joints) {
    j.a_m += s * params_.dh_length_sigma_m * length(dh_rng);
    j.d_m += s * params_.dh_length_sigma_m * length(dh_rng);
    j.alpha_rad += s * params_.dh_angle_sigma_deg * kDegToRad * angle(dh_rng);
    j.theta_offset_rad += s * params_.dh_angle_sigma_deg * kDegToRad * angle(dh_rng);
  }
  if (!params_.calibrate_hand_eye) return;
  // The dots are what the true arm and mount show the camera; the calibration reads the joints
  // through the encoders and the perturbed table, as the real cell's calibration does.
  calib::SimulationParams sp;
  sp.num_views = params_.hand_eye_views;
  sp.noise_px = s * params_.hand_eye_dot_sigma_px;
  sp.seed = stream(seed, kHandEyeStream);
  sp.T_flange_cam = true_X_;
  try {
    calib::HandEyeObservations obs = calib::simulateObservations(sp, true_robot_);
    obs.robot = reported_robot_;
    std::mt19937_64 joint_rng(stream(seed, kHandEyeJointStream));
    for (auto& v : obs.views)
      v.q_rad = readEncoders(reported_robot_, v.q_rad, s * params_.joint_sigma_deg * kDegToRad, joint_rng);
    obs.ground_truth.reset();  // the calibration must not see the answer
    calib::HandEyeParams hp;
    hp.compute_covariance = false;  // only X is used
    hand_eye_ = calib::calibrateHandEye(obs, hp);
  } catch (const Error& e) {
    throw e.withContext("pose_error: the hand-eye calibration on simulated dots failed");
  }
  reported_X_ = hand_eye_->T_flange_cam;
}

PoseErrorModel::Poses PoseErrorModel::poses(const Eigen::Isometry3d& T_world_base, const Eigen::VectorXd& q_rad,
                                            std::uint64_t view_seed) const {
  Poses p;
  p.T_world_cam_true = T_world_base * robot::forwardKinematics(true_robot_, q_rad) * true_X_;
  std::mt19937_64 rng(view_seed);
  p.q_reported_rad = readEncoders(true_robot_, q_rad, params_.scale * params_.joint_sigma_deg * kDegToRad, rng);
  p.T_world_cam_reported = T_world_base * robot::forwardKinematics(reported_robot_, p.q_reported_rad) * reported_X_;
  return p;
}

namespace detail {

PoseErrorParams parsePoseError(const nlohmann::json& j, const std::string& ctx) {
  if (j.is_string()) return PoseErrorParams::forLevel(parsePoseErrorLevel(j.get<std::string>(), ctx));
  if (!j.is_object())
    throw Error(fmt::format("{}: must be a level name (none, robot) or an object of fields", ctx),
                ErrorCode::kInvalidFile);
  json::expectKeys(j,
                   {"level", "scale", "joint_sigma_deg", "dh_length_sigma_m", "dh_angle_sigma_deg",
                    "calibrate_hand_eye", "hand_eye_views", "hand_eye_dot_sigma_px"},
                   ctx);
  PoseErrorLevel level = PoseErrorLevel::kRobot;  // an object tunes the robot's errors unless it says otherwise
  if (const auto it = j.find("level"); it != j.end()) {
    if (!it->is_string())
      throw Error(fmt::format("{}: 'level' must be \"none\" or \"robot\"", ctx), ErrorCode::kInvalidFile);
    level = parsePoseErrorLevel(it->get<std::string>(), ctx);
  }
  PoseErrorParams p = PoseErrorParams::forLevel(level);
  p.scale = json::numberOr(j, "scale", p.scale, ctx);
  p.joint_sigma_deg = json::numberOr(j, "joint_sigma_deg", p.joint_sigma_deg, ctx);
  p.dh_length_sigma_m = json::numberOr(j, "dh_length_sigma_m", p.dh_length_sigma_m, ctx);
  p.dh_angle_sigma_deg = json::numberOr(j, "dh_angle_sigma_deg", p.dh_angle_sigma_deg, ctx);
  p.calibrate_hand_eye = json::booleanOr(j, "calibrate_hand_eye", p.calibrate_hand_eye, ctx);
  if (const auto it = j.find("hand_eye_views"); it != j.end())
    p.hand_eye_views = static_cast<int>(json::integer(*it, 3, 1000, ctx + ": hand_eye_views"));
  p.hand_eye_dot_sigma_px = json::numberOr(j, "hand_eye_dot_sigma_px", p.hand_eye_dot_sigma_px, ctx);
  try {
    // A value out of range in the file makes it a bad file (kInvalidFile), as the header says.
    core::asFileError([&] { p.check(); });
  } catch (const Error& e) {
    throw e.withContext(ctx);
  }
  return p;
}

nlohmann::json poseErrorJson(const PoseErrorParams& p) {
  return {{"level", std::string(poseErrorLevelName(p.level))},
          {"scale", p.scale},
          {"joint_sigma_deg", p.joint_sigma_deg},
          {"dh_length_sigma_m", p.dh_length_sigma_m},
          {"dh_angle_sigma_deg", p.dh_angle_sigma_deg},
          {"calibrate_hand_eye", p.calibrate_hand_eye},
          {"hand_eye_views", p.hand_eye_views},
          {"hand_eye_dot_sigma_px", p.hand_eye_dot_sigma_px}};
}

}  // namespace detail
}  // namespace facet::sim
