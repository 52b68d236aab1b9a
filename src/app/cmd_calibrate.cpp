// facet calibrate: hand-eye calibration of the ENSENSO N10 on the LWR 4 flange from plate images and
// joint angles (--images), from an observation file of dots, or simulated observations (and their
// rendered images) with a known ground truth to try the pipeline.
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>

#include <cmath>
#include <numbers>
#include <optional>
#include <string>

#include "app/commands.hpp"
#include "app/report_html.hpp"
#include "core/image_io.hpp"
#include "core/json_util.hpp"
#include "facet/calib/hand_eye.hpp"
#include "facet/calib/image_views.hpp"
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
  std::string images;        // folder of plate images (with --joints)
  std::string joints;        // joint file of the images
  std::string camera;        // sensor file (calib/ensenso_n10.json format); default the nominal N10
  std::string render;        // --simulate: also render the views' images into this folder
  double min_visible = 1.0;  // --simulate: share of the plate that must be in view
  std::string report;        // folder for report.html and the detections drawn over each image
  std::string dots;          // write the detected dots as an observation file
  std::string truth;         // observation file with the ground truth (what --render writes)
};

calib::DotPlate plateOf(const CalibrateOptions& o) {
  return o.plate.empty() ? calib::DotPlate{} : calib::loadPlate(o.plate);
}

sensor::StereoCamera cameraOf(const CalibrateOptions& o) {
  return o.camera.empty() ? sensor::nominalEnsensoN10().camera : sensor::loadSensorConfig(o.camera).camera;
}

// The rendered image set of simulated observations: NAME.left.png / NAME.right.png, joints.txt and
// truth.json (the noise-free dots and the ground truth), read back by --images DIR --joints DIR/joints.txt.
void writeRenderedViews(const calib::HandEyeObservations& obs, const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  const std::vector<calib::ViewImages> images = calib::renderObservationImages(obs);
  std::string joints = "# pose name, then joints 1..7 in radians; images NAME.left.png, NAME.right.png\n";
  for (std::size_t v = 0; v < obs.views.size(); ++v) {
    const std::string name = fmt::format("view-{:03d}", v);
    calib::saveGreyPng(images[v].left, dir / (name + (images[v].right.width > 0 ? ".left.png" : ".png")));
    if (images[v].right.width > 0) calib::saveGreyPng(images[v].right, dir / (name + ".right.png"));
    joints += name;
    for (Eigen::Index i = 0; i < obs.views[v].q_rad.size(); ++i)
      joints += fmt::format(" {:.17g}", obs.views[v].q_rad[i]);
    joints += "\n";
  }
  facet::json::writeFileAtomic(dir / "joints.txt", joints);
  calib::saveObservations(obs, (dir / "truth.json").string());
}

void runSimulate(const CalibrateOptions& o) {
  calib::SimulationParams sp;
  if (!o.render.empty()) {
    sp = calib::imageSetSimulation(o.simulate, o.seed, o.min_visible);
  } else {
    sp.num_views = o.simulate;
    sp.noise_px = o.noise_px;
    sp.seed = o.seed;
    sp.min_visible_fraction = o.min_visible;
  }
  sp.outlier_fraction = o.outliers;
  sp.stereo = o.stereo;
  const robot::RobotModel robot = o.robot.empty() ? robot::lwr4Nominal() : robot::loadRobotModel(o.robot);
  const calib::HandEyeObservations obs = calib::simulateObservations(sp, robot, cameraOf(o), plateOf(o));
  if (!o.out.empty()) calib::saveObservations(obs, o.out);
  if (!o.render.empty()) writeRenderedViews(obs, o.render);
  fmt::print("simulated {} views ({} corrupted), noise {} px, seed {}: wrote {}\n", obs.views.size(),
             obs.ground_truth->corrupted_views.size(), sp.noise_px, o.seed,
             o.render.empty() ? o.out
                              : fmt::format("{} (images, joints.txt, truth.json){}", o.render,
                                            o.out.empty() ? "" : " and " + o.out));
}

calib::HandEyeParams paramsOf(const CalibrateOptions& o) {
  calib::HandEyeParams params;
  if (o.loss == "cauchy")
    params.loss = calib::RobustLoss::kCauchy;
  else if (o.loss == "huber")
    params.loss = calib::RobustLoss::kHuber;
  else if (o.loss == "none")
    params.loss = calib::RobustLoss::kNone;
  else
    throw Error(fmt::format("calibrate: --loss '{}' is not one of cauchy, huber, none", o.loss));
  params.loss_scale_px = o.loss_scale_px;
  params.estimate_joint_offsets = o.joint_offsets;
  params.use_right_camera = !o.left_only;
  return params;
}

void printResult(const calib::HandEyeResult& r, const std::optional<calib::HandEyeGroundTruth>& truth) {
  const Eigen::Vector3d t_mm = r.T_flange_cam.translation() * 1000.0;
  const Eigen::AngleAxisd aa(r.T_flange_cam.linear());
  fmt::print(
      "hand-eye from {} views: t_flange_cam = ({:.2f}, {:.2f}, {:.2f}) mm, rotation {:.3f}° "
      "about ({:.3f}, {:.3f}, {:.3f})\n",
      r.num_views, t_mm.x(), t_mm.y(), t_mm.z(), aa.angle() * 180.0 / std::numbers::pi, aa.axis().x(), aa.axis().y(),
      aa.axis().z());
  fmt::print("1-sigma: rotation ({:.4f}, {:.4f}, {:.4f})°, translation ({:.3f}, {:.3f}, {:.3f}) mm\n",
             r.sigma_rot_deg.x(), r.sigma_rot_deg.y(), r.sigma_rot_deg.z(), r.sigma_trans_mm.x(), r.sigma_trans_mm.y(),
             r.sigma_trans_mm.z());
  std::string outliers;
  for (int v : r.outlier_views) outliers += fmt::format("{}{}", outliers.empty() ? "" : ", ", v);
  fmt::print("RMS reprojection {:.3f} px over inliers; outlier views: {}; {:.1f} ms\n", r.rms_px,
             outliers.empty() ? "none" : outliers, r.solve_time_ms);
  if (truth) {
    fmt::print(
        "vs ground truth: rotation error {:.5f}°, translation error {:.4f} mm "
        "(closed form: {:.4f}°, {:.3f} mm)\n",
        calib::rotationErrorDeg(r.T_flange_cam, truth->T_flange_cam),
        calib::translationErrorMm(r.T_flange_cam, truth->T_flange_cam),
        calib::rotationErrorDeg(r.T_flange_cam_closed_form, truth->T_flange_cam),
        calib::translationErrorMm(r.T_flange_cam_closed_form, truth->T_flange_cam));
  }
}

void runCalibrate(const CalibrateOptions& o) {
  calib::HandEyeObservations obs = calib::loadObservations(o.observations);
  if (!o.robot.empty()) obs.robot = robot::loadRobotModel(o.robot);
  const calib::HandEyeParams params = paramsOf(o);
  const calib::HandEyeResult r = calib::calibrateHandEye(obs, params);
  calib::saveHandEyeResult(r, params, o.out);
  printResult(r, obs.ground_truth);
  fmt::print("wrote {}\n", o.out);
}

// Per image: detected or why not, dots, and the reprojection through the calibrated chain.
std::vector<calib::ImageResidual> imageResiduals(const calib::ImageObservations& io, const calib::HandEyeResult& r) {
  std::vector<calib::ImageResidual> out;
  for (const calib::ImageOutcome& img : io.images) {
    calib::ImageResidual res;
    res.view = img.view;
    res.camera = img.camera;
    res.file = img.path.filename().string();
    res.detected = img.detection.ok();
    res.used = img.used;
    res.rejection = calib::rejectionName(img.detection.rejection);
    res.message = img.detection.message;
    res.dots_seen = img.detection.num_seen;
    res.grid_rms_px = img.detection.grid_rms_px;
    for (std::size_t v = 0; v < io.view_names.size() && img.used; ++v)
      if (io.view_names[v] == img.view)
        res.reprojection_rms_px = calib::reprojectionRmsPx(io.observations, r, v, img.camera == "right");
    out.push_back(res);
  }
  return out;
}

// Dot errors against the truth of a rendered set (truth.json): RMS and worst, over detected dots of the
// poses whose joint angles the truth holds.
void printDotTruth(const calib::ImageObservations& io, const calib::HandEyeObservations& truth) {
  double ss = 0.0, worst = 0.0;
  int n = 0;
  for (std::size_t v = 0; v < io.view_names.size(); ++v) {
    // The truth's view of the same pose: the joint file holds its angles to every digit.
    const auto match = std::find_if(truth.views.begin(), truth.views.end(), [&](const calib::HandEyeView& t) {
      return t.q_rad.size() == io.observations.views[v].q_rad.size() && t.q_rad == io.observations.views[v].q_rad;
    });
    if (match == truth.views.end()) continue;
    const auto t = static_cast<std::size_t>(match - truth.views.begin());
    auto add = [&](const std::vector<Eigen::Vector2d>& got, const std::vector<bool>& seen,
                   const std::vector<Eigen::Vector2d>& want) {
      for (std::size_t k = 0; k < got.size() && k < want.size(); ++k) {
        if (!calib::dotSeen(seen, k)) continue;
        const double e = (got[k] - want[k]).norm();
        ss += e * e, worst = std::max(worst, e), ++n;
      }
    };
    add(io.observations.views[v].dots_left_px, io.observations.views[v].seen_left, truth.views[t].dots_left_px);
    if (!io.observations.views[v].dots_right_px.empty())
      add(io.observations.views[v].dots_right_px, io.observations.views[v].seen_right, truth.views[t].dots_right_px);
  }
  if (n > 0)
    fmt::print("dots vs truth: RMS {:.4f} px, worst {:.3f} px over {} dots\n", std::sqrt(ss / n), worst, n);
  else
    fmt::print("dots vs truth: no pose of the truth file has the images' joint angles\n");
}

void writeReport(const CalibrateOptions& o, const calib::ImageObservations& io, const nlohmann::json& result) {
  const std::filesystem::path dir = o.report;
  std::filesystem::create_directories(dir / "images");
  for (const calib::ImageOutcome& img : io.images) {
    if (img.image.width == 0) continue;
    io::writePngRgb(dir / "images" / fmt::format("{}.{}.png", img.view, img.camera), img.image.width, img.image.height,
                    calib::drawDetection(img.image, img.detection, io.observations.plate));
  }
  facet::json::writeFileAtomic(dir / "result.json", result.dump(2) + "\n");
  report::Page page;
  page.title = fmt::format("facet calibrate: {}", o.images);
  page.facts = {{"images", o.images}, {"joints", o.joints}, {"result", o.out}};
  page.calibration = report::CalibrationPart{"result.json", "images"};
  fmt::print("wrote {}\n", report::write(dir, page, {{"result.json", result}}).string());
}

void runFromImages(const CalibrateOptions& o) {
  calib::HandEyeObservations setup;
  if (!o.robot.empty()) setup.robot = robot::loadRobotModel(o.robot);
  setup.camera = cameraOf(o);
  setup.plate = plateOf(o);
  calib::ImageViewsParams ip;
  ip.keep_images = !o.report.empty();
  const calib::ImageObservations io =
      calib::observationsFromImages(calib::loadImageViews(o.images, o.joints), setup, ip);
  int detected = 0;
  for (const calib::ImageOutcome& img : io.images) {
    detected += img.detection.ok() ? 1 : 0;
    if (!img.detection.ok()) fmt::print("rejected {} ({}): {}\n", img.path.string(), img.camera, img.detection.message);
  }
  fmt::print("plate found in {} of {} images; {} poses kept\n", detected, io.images.size(),
             io.observations.views.size());
  if (!o.dots.empty()) calib::saveObservations(io.observations, o.dots);
  std::optional<calib::HandEyeObservations> truth;
  if (!o.truth.empty()) truth = calib::loadObservations(o.truth);
  if (truth) printDotTruth(io, *truth);
  const calib::HandEyeParams params = paramsOf(o);
  const calib::HandEyeResult r = calib::calibrateHandEye(io.observations, params);
  const std::vector<calib::ImageResidual> residuals = imageResiduals(io, r);
  calib::saveHandEyeResult(r, params, o.out, residuals);
  printResult(r, truth ? truth->ground_truth : std::nullopt);
  fmt::print("wrote {}\n", o.out);
  if (!o.report.empty()) writeReport(o, io, nlohmann::json::parse(calib::toJson(r, params, residuals)));
}

}  // namespace

void addCalibrateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "calibrate",
      "Hand-eye calibration (X = T_flange_cam) from plate images and joint angles (--images), an observation "
      "file of dots, or --simulate one (--render: with its images)");
  static CalibrateOptions o;
  cmd->add_option("observations", o.observations, "observation file (JSON, docs/calibration.md)");
  cmd->add_option("--out", o.out, "result file (calibrate) or observation file (--simulate)");
  cmd->add_option("--simulate", o.simulate, "write N simulated views with a known ground truth instead");
  cmd->add_option("--noise-px", o.noise_px, "simulation: dot noise sigma in pixels")->capture_default_str();
  cmd->add_option("--outliers", o.outliers, "simulation: fraction of views with shifted dots")->capture_default_str();
  cmd->add_option("--seed", o.seed, "simulation: random seed")->capture_default_str();
  cmd->add_flag("--stereo", o.stereo, "simulation: also write the right camera's dots (and images)");
  cmd->add_option("--robot", o.robot, "robot DH file (default: built-in LWR 4, same as calib/kuka_lwr4.json)");
  cmd->add_option("--plate", o.plate, "plate file (default: calib/plate.json values)");
  cmd->add_option("--loss", o.loss, "robust loss: cauchy, huber or none")->capture_default_str();
  cmd->add_option("--loss-scale-px", o.loss_scale_px, "where the robust loss bends, px")->capture_default_str();
  cmd->add_flag("--joint-offsets", o.joint_offsets, "also refine zero offsets of joints 2..6");
  cmd->add_flag("--left-only", o.left_only, "ignore the right camera's dots");
  cmd->add_option("--images", o.images,
                  "folder of plate images NAME.left.png / NAME.right.png (or NAME.png), with --joints");
  cmd->add_option("--joints", o.joints, "joint file of the images: lines 'NAME q1 ... q7' in radians");
  cmd->add_option("--camera", o.camera, "sensor file of the camera (default: nominal N10, calib/ensenso_n10.json)");
  cmd->add_option("--report", o.report, "--images: write report.html with the detections drawn over each image here");
  cmd->add_option("--dots", o.dots, "--images: also write the detected dots as an observation file");
  cmd->add_option("--truth", o.truth, "--images: observation file with the ground truth (--render's truth.json)");
  cmd->add_option("--render", o.render, "--simulate: also render each view's images, joints.txt and truth.json here");
  cmd->add_option("--min-visible", o.min_visible, "--simulate: share of the plate's dots that must be in the image")
      ->capture_default_str();
  cmd->callback([] {
    if (o.simulate != 0) {
      if (!o.observations.empty() || !o.images.empty())
        throw Error("calibrate: give one of an observation file, --images DIR or --simulate N");
      if (o.simulate < 0) throw Error(fmt::format("calibrate: --simulate {} must be > 0", o.simulate));
      if (o.out.empty() && o.render.empty()) throw Error("calibrate: --simulate needs --out FILE or --render DIR");
      runSimulate(o);
      return;
    }
    if (o.out.empty()) throw Error("calibrate: --out FILE is required");
    if (!o.images.empty()) {
      if (!o.observations.empty()) throw Error("calibrate: give either an observation file or --images DIR, not both");
      if (o.joints.empty()) throw Error("calibrate: --images needs --joints FILE (the robot's joint angles per image)");
      runFromImages(o);
    } else {
      if (o.observations.empty())
        throw Error("calibrate: no observation file given (or use --images DIR --joints FILE, or --simulate N)");
      runCalibrate(o);
    }
  });
}

}  // namespace facet::app
