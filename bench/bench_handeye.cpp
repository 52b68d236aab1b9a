// Hand-eye on the same observations: our Park–Martin closed form, our Ceres refinement (the whole
// calibrateHandEye call), and OpenCV's calibrateHandEye with its five methods, all given the same
// per-view plate poses from our PnP. Two sets: handeye/<method> on synthetic dots (30 views, 0.2 px
// Gaussian noise, 7 × 9 dot plate), and handeye_images/<method> on the dots detected in rendered
// stereo images of 20 poses with at least 60 % of the plate in view (the chain `facet calibrate
// --images` runs). Counters rot_err_deg and trans_err_mm against the ground truth. plate/detect times
// one detection on a rendered image (counter dot_rms_px against the truth over all 40 images).
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "facet/calib/hand_eye.hpp"
#include "facet/calib/hand_eye_sim.hpp"
#include "facet/calib/image_views.hpp"
#include "facet/calib/plate_image.hpp"
#include "facet/robot/kinematics.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <Eigen/Core>
#include <opencv2/core/eigen.hpp>

using namespace facet::calib;
using namespace facet::robot;

namespace {

struct Data {
  HandEyeObservations obs;
  std::vector<Eigen::Isometry3d> T_base_flange;
  std::vector<Eigen::Isometry3d> T_cam_plate;
};

void addPlatePoses(Data& out) {
  const std::vector<Eigen::Vector3d> p_plate = plateDots(out.obs.plate);
  for (const HandEyeView& v : out.obs.views) {
    out.T_base_flange.push_back(forwardKinematics(out.obs.robot, v.q_rad));
    out.T_cam_plate.push_back(estimatePlatePose(out.obs.camera.left, p_plate, v.dots_left_px, v.seen_left));
  }
}

const Data& dotData() {
  static const Data d = [] {
    Data out;
    SimulationParams sp;
    sp.num_views = 30;
    sp.noise_px = 0.2;
    sp.seed = 7;
    out.obs = simulateObservations(sp);
    addPlatePoses(out);
    return out;
  }();
  return d;
}

struct ImageSet {
  HandEyeObservations truth;
  std::vector<ViewImages> images;
  double dot_rms_px = 0.0;
  int detected = 0;
};

const ImageSet& imageSet() {
  static const ImageSet set = [] {
    ImageSet s;
    s.truth = simulateObservations(imageSetSimulation(20, 3));
    s.images = renderObservationImages(s.truth);
    return s;
  }();
  return set;
}

// The observations from the detected dots (views whose left image was detected).
const Data& imageData() {
  static const Data d = [] {
    const ImageSet& set = imageSet();
    Data out;
    out.obs = set.truth;
    out.obs.views.clear();
    for (std::size_t v = 0; v < set.truth.views.size(); ++v) {
      const PlateDetection left = detectPlate(set.images[v].left, set.truth.plate);
      const PlateDetection right = detectPlate(set.images[v].right, set.truth.plate);
      if (auto view = viewFromDetections(set.truth.views[v].q_rad, left, &right)) out.obs.views.push_back(*view);
    }
    addPlatePoses(out);
    return out;
  }();
  return d;
}

using Source = const Data& (*)();

void report(benchmark::State& state, const Data& d, const Eigen::Isometry3d& X) {
  const Eigen::Isometry3d& truth = d.obs.ground_truth->T_flange_cam;
  state.counters["rot_err_deg"] = rotationErrorDeg(X, truth);
  state.counters["trans_err_mm"] = translationErrorMm(X, truth);
}

void BM_ClosedForm(benchmark::State& state, Source source) {
  const Data& d = source();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  for (auto _ : state) {
    X = solveAxXbParkMartin(d.T_base_flange, d.T_cam_plate);
    benchmark::DoNotOptimize(X);
  }
  report(state, d, X);
}

void BM_Ceres(benchmark::State& state, Source source) {
  const Data& d = source();
  HandEyeResult r;
  for (auto _ : state) {
    r = calibrateHandEye(d.obs);  // plate poses + closed form + Ceres + covariance
    benchmark::DoNotOptimize(r);
  }
  report(state, d, r.T_flange_cam);
  state.counters["rms_px"] = r.rms_px;
  state.counters["sigma_rot_deg"] = r.sigma_rot_total_deg;
  state.counters["sigma_trans_mm"] = r.sigma_trans_total_mm;
  state.counters["views"] = static_cast<double>(r.num_views);
}

void BM_CeresNoCovariance(benchmark::State& state, Source source) {
  const Data& d = source();
  HandEyeParams params;
  params.compute_covariance = false;
  HandEyeResult r;
  for (auto _ : state) {
    r = calibrateHandEye(d.obs, params);
    benchmark::DoNotOptimize(r);
  }
  report(state, d, r.T_flange_cam);
}

// OpenCV's own Eigen bridge (opencv2/core/eigen.hpp).
template <typename Matrix>
cv::Mat toCv(const Matrix& m) {
  cv::Mat out;
  cv::eigen2cv(m, out);
  return out;
}

void BM_OpenCv(benchmark::State& state, Source source, cv::HandEyeCalibrationMethod method) {
  const Data& d = source();
  std::vector<cv::Mat> R_gripper2base, t_gripper2base, R_target2cam, t_target2cam;
  for (std::size_t v = 0; v < d.T_base_flange.size(); ++v) {
    R_gripper2base.push_back(toCv(Eigen::Matrix3d(d.T_base_flange[v].linear())));
    t_gripper2base.push_back(toCv(Eigen::Vector3d(d.T_base_flange[v].translation())));
    R_target2cam.push_back(toCv(Eigen::Matrix3d(d.T_cam_plate[v].linear())));
    t_target2cam.push_back(toCv(Eigen::Vector3d(d.T_cam_plate[v].translation())));
  }
  cv::Mat R, t;
  for (auto _ : state) {
    cv::calibrateHandEye(R_gripper2base, t_gripper2base, R_target2cam, t_target2cam, R, t, method);
    benchmark::DoNotOptimize(R.data);
  }
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = R.at<double>(r, c);
    X.translation()[r] = t.at<double>(r, 0);
  }
  report(state, d, X);
}

// One detection on one rendered image (the views in turn); dot_rms_px over all 40 images.
void BM_PlateDetect(benchmark::State& state) {
  const ImageSet& set = imageSet();
  std::size_t k = 0;
  for (auto _ : state) {
    const ViewImages& vi = set.images[k % set.images.size()];
    const PlateDetection d = detectPlate(k % 2 ? vi.right : vi.left, set.truth.plate);
    benchmark::DoNotOptimize(d.num_seen);
    ++k;
  }
  double ss = 0.0;
  int n = 0, detected = 0;
  for (std::size_t v = 0; v < set.images.size(); ++v) {
    for (int cam = 0; cam < 2; ++cam) {
      const PlateDetection d = detectPlate(cam ? set.images[v].right : set.images[v].left, set.truth.plate);
      detected += d.ok() ? 1 : 0;
      const auto& want = cam ? set.truth.views[v].dots_right_px : set.truth.views[v].dots_left_px;
      for (std::size_t i = 0; i < d.seen.size(); ++i)
        if (d.seen[i]) ss += (d.dots_px[i] - want[i]).squaredNorm(), ++n;
    }
  }
  state.counters["dot_rms_px"] = std::sqrt(ss / std::max(1, n));
  state.counters["images_detected"] = detected;
  state.counters["images"] = static_cast<double>(2 * set.images.size());
}
BENCHMARK(BM_PlateDetect)->Name("plate/detect")->Unit(benchmark::kMillisecond);

// The same rows for each observation set, registered once at start-up.
void registerRows(const std::string& prefix, Source source) {
  auto add = [&](const std::string& name, auto fn, auto... args) {
    benchmark::RegisterBenchmark((prefix + "/" + name).c_str(), fn, source, args...)->Unit(benchmark::kMillisecond);
  };
  add("park_martin_closed_form", BM_ClosedForm);
  add("ceres_refined", BM_Ceres);
  add("ceres_refined_no_cov", BM_CeresNoCovariance);
  add("opencv_tsai", BM_OpenCv, cv::CALIB_HAND_EYE_TSAI);
  add("opencv_park", BM_OpenCv, cv::CALIB_HAND_EYE_PARK);
  add("opencv_horaud", BM_OpenCv, cv::CALIB_HAND_EYE_HORAUD);
  add("opencv_andreff", BM_OpenCv, cv::CALIB_HAND_EYE_ANDREFF);
  add("opencv_daniilidis", BM_OpenCv, cv::CALIB_HAND_EYE_DANIILIDIS);
}

const bool kRegistered = (registerRows("handeye", dotData), registerRows("handeye_images", imageData), true);

}  // namespace

BENCHMARK_MAIN();
