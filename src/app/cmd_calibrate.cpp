// facet calibrate: hand-eye calibration of the ENSENSO N10 on the LWR 4 flange, or simulated
// observations with a known ground truth to try the pipeline.
#include <fmt/format.h>

#include <cmath>
#include <numbers>
#include <optional>
#include <string>

#include "app/commands.hpp"
#include "facet/calib/hand_eye.hpp"
#include "facet/calib/hand_eye_io.hpp"
#include "facet/calib/hand_eye_sim.hpp"
#include "facet/core/error.hpp"
#include "facet/sensor/camera.hpp"

namespace facet::app {

namespace {

struct CalibrateOptions {
  std::string observations;
  std::string out;
  std::string robot;
  std::string plate;
  int simulate = 0;
  double noise_px = 0.2;
  double outliers = 0.0;
  std::uint64_t seed = 1;
  bool stereo = false;
  std::string loss = "cauchy";
  double loss_scale_px = 1.0;
  bool joint_offsets = false;
  bool left_only = false;
};

void runSimulate(const CalibrateOptions& o) {
  calib::SimulationParams sp;
  sp.num_views = o.simulate;
  sp.noise_px = o.noise_px;
  sp.outlier_fraction = o.outliers;
  sp.seed = o.seed;
  sp.stereo = o.stereo;
  const calib::RobotModel robot = o.robot.empty() ? calib::lwr4Nominal() : calib::loadRobotModel(o.robot);
  const calib::DotPlate plate = o.plate.empty() ? calib::DotPlate{} : calib::loadPlate(o.plate);
  const calib::HandEyeObservations obs =
      calib::simulateObservations(sp, robot, sensor::nominalEnsensoN10().camera, plate);
  calib::saveObservations(obs, o.out);
  fmt::print("simulated {} views ({} corrupted), noise {} px, seed {}: wrote {}\n", obs.views.size(),
             obs.ground_truth->corrupted_views.size(), o.noise_px, o.seed, o.out);
}

void runCalibrate(const CalibrateOptions& o) {
  calib::HandEyeObservations obs = calib::loadObservations(o.observations);
  if (!o.robot.empty()) obs.robot = calib::loadRobotModel(o.robot);
  calib::HandEyeParams params;
  if (o.loss == "cauchy") params.loss = calib::RobustLoss::kCauchy;
  else if (o.loss == "huber") params.loss = calib::RobustLoss::kHuber;
  else if (o.loss == "none") params.loss = calib::RobustLoss::kNone;
  else throw Error(fmt::format("calibrate: --loss '{}' is not one of cauchy, huber, none", o.loss));
  params.loss_scale_px = o.loss_scale_px;
  params.estimate_joint_offsets = o.joint_offsets;
  params.use_right_camera = !o.left_only;
  const calib::HandEyeResult r = calib::calibrateHandEye(obs, params);
  calib::saveHandEyeResult(r, params, o.out);
  const Eigen::Vector3d t_mm = r.T_flange_cam.translation() * 1000.0;
  const Eigen::AngleAxisd aa(r.T_flange_cam.linear());
  fmt::print("hand-eye from {} views: t_flange_cam = ({:.2f}, {:.2f}, {:.2f}) mm, rotation {:.3f}° "
             "about ({:.3f}, {:.3f}, {:.3f})\n",
             r.num_views, t_mm.x(), t_mm.y(), t_mm.z(), aa.angle() * 180.0 / std::numbers::pi, aa.axis().x(),
             aa.axis().y(), aa.axis().z());
  fmt::print("1-sigma: rotation ({:.4f}, {:.4f}, {:.4f})°, translation ({:.3f}, {:.3f}, {:.3f}) mm\n",
             r.sigma_rot_deg.x(), r.sigma_rot_deg.y(), r.sigma_rot_deg.z(), r.sigma_trans_mm.x(),
             r.sigma_trans_mm.y(), r.sigma_trans_mm.z());
  std::string outliers;
  for (int v : r.outlier_views) outliers += fmt::format("{}{}", outliers.empty() ? "" : ", ", v);
  fmt::print("RMS reprojection {:.3f} px over inliers; outlier views: {}; {:.1f} ms\n", r.rms_px,
             outliers.empty() ? "none" : outliers, r.solve_time_ms);
  if (obs.ground_truth) {
    fmt::print("vs ground truth: rotation error {:.5f}°, translation error {:.4f} mm "
               "(closed form: {:.4f}°, {:.3f} mm)\n",
               calib::rotationErrorDeg(r.T_flange_cam, obs.ground_truth->T_flange_cam),
               calib::translationErrorMm(r.T_flange_cam, obs.ground_truth->T_flange_cam),
               calib::rotationErrorDeg(r.T_flange_cam_closed_form, obs.ground_truth->T_flange_cam),
               calib::translationErrorMm(r.T_flange_cam_closed_form, obs.ground_truth->T_flange_cam));
  }
  fmt::print("wrote {}\n", o.out);
}

}  // namespace

void addCalibrateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "calibrate",
      "Hand-eye calibration (X = T_flange_cam) from an observation file, or --simulate one");
  static CalibrateOptions o;
  cmd->add_option("observations", o.observations, "observation file (JSON, docs/calibration.md)");
  cmd->add_option("--out", o.out, "result file (calibrate) or observation file (--simulate)")->required();
  cmd->add_option("--simulate", o.simulate, "write N simulated views with a known ground truth instead");
  cmd->add_option("--noise-px", o.noise_px, "simulation: dot noise sigma in pixels")->capture_default_str();
  cmd->add_option("--outliers", o.outliers, "simulation: fraction of views with shifted dots")->capture_default_str();
  cmd->add_option("--seed", o.seed, "simulation: random seed")->capture_default_str();
  cmd->add_flag("--stereo", o.stereo, "simulation: also write the right camera's dots");
  cmd->add_option("--robot", o.robot, "robot DH file (default: built-in LWR 4, same as calib/kuka_lwr4.json)");
  cmd->add_option("--plate", o.plate, "simulation: plate file (default: calib/plate.json values)");
  cmd->add_option("--loss", o.loss, "robust loss: cauchy, huber or none")->capture_default_str();
  cmd->add_option("--loss-scale-px", o.loss_scale_px, "where the robust loss bends, px")->capture_default_str();
  cmd->add_flag("--joint-offsets", o.joint_offsets, "also refine zero offsets of joints 2..6");
  cmd->add_flag("--left-only", o.left_only, "ignore the right camera's dots");
  cmd->callback([] {
    if (o.simulate != 0) {
      if (!o.observations.empty())
        throw Error("calibrate: give either an observation file or --simulate N, not both");
      if (o.simulate < 0) throw Error(fmt::format("calibrate: --simulate {} must be > 0", o.simulate));
      runSimulate(o);
    } else {
      if (o.observations.empty())
        throw Error("calibrate: no observation file given (or use --simulate N)");
      runCalibrate(o);
    }
  });
}

}  // namespace facet::app
