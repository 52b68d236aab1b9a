// Hand-eye on the same synthetic observations (30 views, 0.2 px dot noise, 7 × 9 dot plate):
// our Park–Martin closed form, our Ceres refinement (the whole calibrateHandEye call), and OpenCV's
// calibrateHandEye with its five methods, all given the same per-view plate poses from our PnP.
// Rows handeye/<method>; counters rot_err_deg and trans_err_mm against the ground truth.
#include <benchmark/benchmark.h>

#include <vector>

#include "facet/calib/hand_eye.hpp"
#include "facet/calib/hand_eye_sim.hpp"
#include "facet/calib/kinematics.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <Eigen/Core>
#include <opencv2/core/eigen.hpp>

using namespace facet::calib;

namespace {

struct Data {
  HandEyeObservations obs;
  std::vector<Eigen::Isometry3d> T_base_flange;
  std::vector<Eigen::Isometry3d> T_cam_plate;
};

const Data& data() {
  static const Data d = [] {
    Data out;
    SimulationParams sp;
    sp.num_views = 30;
    sp.noise_px = 0.2;
    sp.seed = 7;
    out.obs = simulateObservations(sp);
    const std::vector<Eigen::Vector3d> p_plate = plateDots(out.obs.plate);
    for (const HandEyeView& v : out.obs.views) {
      out.T_base_flange.push_back(forwardKinematics(out.obs.robot, v.q_rad));
      out.T_cam_plate.push_back(estimatePlatePose(out.obs.camera.left, p_plate, v.dots_left_px));
    }
    return out;
  }();
  return d;
}

void report(benchmark::State& state, const Eigen::Isometry3d& X) {
  const Eigen::Isometry3d& truth = data().obs.ground_truth->T_flange_cam;
  state.counters["rot_err_deg"] = rotationErrorDeg(X, truth);
  state.counters["trans_err_mm"] = translationErrorMm(X, truth);
}

void BM_ClosedForm(benchmark::State& state) {
  const Data& d = data();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  for (auto _ : state) {
    X = solveAxXbParkMartin(d.T_base_flange, d.T_cam_plate);
    benchmark::DoNotOptimize(X);
  }
  report(state, X);
}
BENCHMARK(BM_ClosedForm)->Name("handeye/park_martin_closed_form")->Unit(benchmark::kMillisecond);

void BM_Ceres(benchmark::State& state) {
  const Data& d = data();
  HandEyeResult r;
  for (auto _ : state) {
    r = calibrateHandEye(d.obs);  // plate poses + closed form + Ceres + covariance
    benchmark::DoNotOptimize(r);
  }
  report(state, r.T_flange_cam);
  state.counters["rms_px"] = r.rms_px;
  state.counters["sigma_rot_deg"] = r.sigma_rot_total_deg;
  state.counters["sigma_trans_mm"] = r.sigma_trans_total_mm;
}
BENCHMARK(BM_Ceres)->Name("handeye/ceres_refined")->Unit(benchmark::kMillisecond);

void BM_CeresNoCovariance(benchmark::State& state) {
  const Data& d = data();
  HandEyeParams params;
  params.compute_covariance = false;
  HandEyeResult r;
  for (auto _ : state) {
    r = calibrateHandEye(d.obs, params);
    benchmark::DoNotOptimize(r);
  }
  report(state, r.T_flange_cam);
}
BENCHMARK(BM_CeresNoCovariance)->Name("handeye/ceres_refined_no_cov")->Unit(benchmark::kMillisecond);

// OpenCV's own Eigen bridge (opencv2/core/eigen.hpp).
template <typename Matrix>
cv::Mat toCv(const Matrix& m) {
  cv::Mat out;
  cv::eigen2cv(m, out);
  return out;
}

void BM_OpenCv(benchmark::State& state, cv::HandEyeCalibrationMethod method) {
  const Data& d = data();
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
  report(state, X);
}
BENCHMARK_CAPTURE(BM_OpenCv, tsai, cv::CALIB_HAND_EYE_TSAI)->Name("handeye/opencv_tsai")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OpenCv, park, cv::CALIB_HAND_EYE_PARK)->Name("handeye/opencv_park")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OpenCv, horaud, cv::CALIB_HAND_EYE_HORAUD)->Name("handeye/opencv_horaud")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OpenCv, andreff, cv::CALIB_HAND_EYE_ANDREFF)->Name("handeye/opencv_andreff")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OpenCv, daniilidis, cv::CALIB_HAND_EYE_DANIILIDIS)->Name("handeye/opencv_daniilidis")->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
