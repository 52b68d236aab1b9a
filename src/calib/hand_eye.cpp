#include "facet/calib/hand_eye.hpp"

#include "robot/dh.hpp"
#include "calib/internal/self_check.hpp"
#include "facet/core/error.hpp"

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <fmt/format.h>

#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <optional>
#include <utility>

namespace facet::calib {

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

Eigen::Vector3d logRotation(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d projectToRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

// Messages name the fields as the observation file spells them (fx_px, ...).
void validateIntrinsics(const sensor::PinholeCamera& c, const char* which) {
  if (!(c.fx > 0.0) || !(c.fy > 0.0) || !std::isfinite(c.fx) || !std::isfinite(c.fy))
    throw Error(fmt::format("camera {}: focal lengths fx_px={}, fy_px={} must be > 0", which, c.fx, c.fy));
  if (c.width <= 0 || c.height <= 0)
    throw Error(fmt::format("camera {}: image size {}×{} must be positive", which, c.width, c.height));
  if (!std::isfinite(c.cx) || !std::isfinite(c.cy))
    throw Error(fmt::format("camera {}: principal point is not finite", which));
}

void validateDots(const std::vector<Eigen::Vector2d>& dots, const std::vector<bool>& seen, std::size_t expected,
                  std::size_t view, const char* which) {
  if (dots.size() != expected)
    throw Error(
        fmt::format("view {}: {} {} dots given, plate has {} (an unseen dot is still an "
                    "entry, marked unseen)",
                    view, dots.size(), which, expected));
  if (!seen.empty() && seen.size() != expected)
    throw Error(fmt::format("view {}: {} {} seen flags for {} dots", view, seen.size(), which, expected));
  std::size_t n_seen = 0;
  for (std::size_t k = 0; k < dots.size(); ++k) {
    if (!dotSeen(seen, k)) continue;
    ++n_seen;
    if (!dots[k].allFinite()) throw Error(fmt::format("view {}: {} dot {} is not finite", view, which, k));
  }
  if (n_seen < kMinSeenDots)
    throw Error(fmt::format("view {}: {} {} dots seen, at least {} needed", view, n_seen, which, kMinSeenDots));
}

// Reprojection residual of one dot through base → flange → camera → (left or right) sensor.
// Unknowns: q_base_plate, t_base_plate, q_flange_cam, t_flange_cam (Eigen quaternions x,y,z,w).
struct DotResidual {
  DotResidual(const Eigen::Vector3d& p_plate, const Eigen::Vector2d& dot_px, const sensor::PinholeCamera& camera,
              const Eigen::Isometry3d& T_flange_base, const Eigen::Isometry3d& T_sensor_cam)
      : p_plate_(p_plate),
        dot_px_(dot_px),
        camera_(camera),
        T_flange_base_(T_flange_base),
        T_sensor_cam_(T_sensor_cam) {}

  template <typename T>
  bool operator()(const T* q_bp, const T* t_bp, const T* q_fc, const T* t_fc, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> R_bp(q_bp);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> tr_bp(t_bp);
    const Eigen::Map<const Eigen::Quaternion<T>> R_fc(q_fc);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> tr_fc(t_fc);
    const Eigen::Matrix<T, 3, 1> p_base = R_bp.toRotationMatrix() * p_plate_.cast<T>() + tr_bp;
    const Eigen::Matrix<T, 3, 1> p_flange = transformConst(T_flange_base_, p_base);
    const Eigen::Matrix<T, 3, 1> p_cam = R_fc.conjugate() * (p_flange - tr_fc);
    return projectResidual(p_cam, r);
  }

  // Constant pose times a Jet vector as scalar × Jet products, so no zero derivatives are carried.
  template <typename T>
  static Eigen::Matrix<T, 3, 1> transformConst(const Eigen::Isometry3d& A, const Eigen::Matrix<T, 3, 1>& p) {
    Eigen::Matrix<T, 3, 1> out;
    for (int i = 0; i < 3; ++i)
      out[i] = A.linear()(i, 0) * p[0] + A.linear()(i, 1) * p[1] + A.linear()(i, 2) * p[2] + A.translation()[i];
    return out;
  }

  template <typename T>
  bool projectResidual(const Eigen::Matrix<T, 3, 1>& p_cam, T* r) const {
    const Eigen::Matrix<T, 3, 1> p = transformConst(T_sensor_cam_, p_cam);
    if (!(p.z() > T(1e-6))) return false;
    const T inv_z = 1.0 / p.z();
    r[0] = camera_.fx * (p.x() * inv_z) + (camera_.cx - dot_px_.x());
    r[1] = camera_.fy * (p.y() * inv_z) + (camera_.cy - dot_px_.y());
    return true;
  }

  Eigen::Vector3d p_plate_;
  Eigen::Vector2d dot_px_;
  sensor::PinholeCamera camera_;
  Eigen::Isometry3d T_flange_base_;
  Eigen::Isometry3d T_sensor_cam_;
};

// Same, with the flange pose recomputed from q and refined joint zero offsets. The offsets block
// has as many entries as the robot has joints, hence the dynamic cost function.
struct DotResidualWithOffsets {
  DotResidualWithOffsets(const DotResidual& base, const robot::RobotModel& robot, const Eigen::VectorXd& q)
      : base_(base), robot_(robot), q_(q) {}

  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> R_bp(p[0]);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> tr_bp(p[1]);
    const Eigen::Map<const Eigen::Quaternion<T>> R_fc(p[2]);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> tr_fc(p[3]);
    const auto T_base_flange = robot::forwardKinematicsT<T>(robot_, q_, p[4]);
    const Eigen::Matrix<T, 3, 1> p_base = R_bp * base_.p_plate_.cast<T>() + tr_bp;
    const Eigen::Matrix<T, 3, 1> p_flange = T_base_flange.inverse() * p_base;
    const Eigen::Matrix<T, 3, 1> p_cam = R_fc.conjugate() * (p_flange - tr_fc);
    return base_.projectResidual(p_cam, r);
  }

  DotResidual base_;
  const robot::RobotModel& robot_;
  Eigen::VectorXd q_;
};

// The same residual with hand-derived Jacobians: the refinement's run time is dominated by the
// residuals, and auto-differentiation with 14-wide Jets took about half of it (perf, 30 views).
// For a unit quaternion q = (u, w): R v = v + 2w (u×v) + 2 u×(u×v), so
//   ∂(Rv)/∂u = 2(−w[v]× + (u·v)I + u vᵀ − 2 v uᵀ),  ∂(Rv)/∂w = 2 u×v,
// and Rᵀ v is the same with u → −u. Ceres multiplies these ambient Jacobians by the manifold's.
class DotCostAnalytic final : public ceres::SizedCostFunction<2, 4, 3, 4, 3> {
 public:
  explicit DotCostAnalytic(const DotResidual& r) : r_(r) {}

  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    const Eigen::Map<const Eigen::Quaterniond> q_bp(p[0]);
    const Eigen::Map<const Eigen::Vector3d> t_bp(p[1]);
    const Eigen::Map<const Eigen::Quaterniond> q_fc(p[2]);
    const Eigen::Map<const Eigen::Vector3d> t_fc(p[3]);
    const Eigen::Matrix3d R_bp = q_bp.toRotationMatrix();
    const Eigen::Matrix3d R_fc = q_fc.toRotationMatrix();
    const Eigen::Matrix3d& A = r_.T_flange_base_.linear();
    const Eigen::Matrix3d& S = r_.T_sensor_cam_.linear();
    const Eigen::Vector3d p_base = R_bp * r_.p_plate_ + t_bp;
    const Eigen::Vector3d d = A * p_base + r_.T_flange_base_.translation() - t_fc;
    const Eigen::Vector3d p_cam = R_fc.transpose() * d;
    const Eigen::Vector3d ps = S * p_cam + r_.T_sensor_cam_.translation();
    if (!(ps.z() > 1e-6)) return false;
    const double iz = 1.0 / ps.z();
    residuals[0] = r_.camera_.fx * ps.x() * iz + r_.camera_.cx - r_.dot_px_.x();
    residuals[1] = r_.camera_.fy * ps.y() * iz + r_.camera_.cy - r_.dot_px_.y();
    if (jacobians == nullptr) return true;
    Eigen::Matrix<double, 2, 3> Jp;
    Jp << r_.camera_.fx * iz, 0.0, -r_.camera_.fx * ps.x() * iz * iz, 0.0, r_.camera_.fy * iz,
        -r_.camera_.fy * ps.y() * iz * iz;
    const Eigen::Matrix<double, 2, 3> J_cam = Jp * S;                  // ∂r/∂p_cam
    const Eigen::Matrix<double, 2, 3> J_d = J_cam * R_fc.transpose();  // ∂r/∂d
    const Eigen::Matrix<double, 2, 3> J_base = J_d * A;                // ∂r/∂p_base
    if (jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 2, 4, Eigen::RowMajor>> J(jacobians[0]);
      J = J_base * rotateJacobian(q_bp.vec(), q_bp.w(), r_.p_plate_);
    }
    if (jacobians[1] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians[1]);
      J = J_base;
    }
    if (jacobians[2] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 2, 4, Eigen::RowMajor>> J(jacobians[2]);
      Eigen::Matrix<double, 3, 4> dRt = rotateJacobian(-q_fc.vec(), q_fc.w(), d);
      dRt.leftCols<3>() *= -1.0;  // chain rule through u → −u
      J = J_cam * dRt;
    }
    if (jacobians[3] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians[3]);
      J = -J_d;
    }
    return true;
  }

 private:
  // ∂(R(u, w) v)/∂(u, w), columns in Eigen's coefficient order (x, y, z, w).
  static Eigen::Matrix<double, 3, 4> rotateJacobian(const Eigen::Vector3d& u, double w, const Eigen::Vector3d& v) {
    Eigen::Matrix3d vx;
    vx << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
    Eigen::Matrix<double, 3, 4> J;
    J.leftCols<3>() =
        2.0 * (-w * vx + u.dot(v) * Eigen::Matrix3d::Identity() + u * v.transpose() - 2.0 * v * u.transpose());
    J.col(3) = 2.0 * u.cross(v);
    return J;
  }

  DotResidual r_;
};

struct Unknowns {
  Eigen::Quaterniond q_base_plate;
  Eigen::Vector3d t_base_plate;
  Eigen::Quaterniond q_flange_cam;
  Eigen::Vector3d t_flange_cam;
  std::vector<double> joint_offsets_rad;
};

struct ResidualRef {
  std::size_t view;
  ceres::ResidualBlockId id;
};

struct BuiltProblem {
  std::unique_ptr<ceres::Problem> problem;
  std::vector<ResidualRef> residuals;
  int num_residuals = 0;
};

ceres::LossFunction* makeLoss(const HandEyeParams& p) {
  switch (p.loss) {
    case RobustLoss::kHuber:
      return new ceres::HuberLoss(p.loss_scale_px);
    case RobustLoss::kCauchy:
      return new ceres::CauchyLoss(p.loss_scale_px);
    case RobustLoss::kNone:
      break;
  }
  return nullptr;
}

BuiltProblem buildProblem(const HandEyeObservations& obs, const HandEyeParams& params,
                          const std::vector<Eigen::Isometry3d>& T_base_flange, const std::vector<bool>& use_view,
                          Unknowns& u) {
  BuiltProblem b;
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::TAKE_OWNERSHIP;
  b.problem = std::make_unique<ceres::Problem>(po);
  ceres::Problem& problem = *b.problem;
  const std::vector<Eigen::Vector3d> p_plate = plateDots(obs.plate);
  const Eigen::Isometry3d T_right_left = obs.camera.T_left_right.inverse();
  for (std::size_t v = 0; v < obs.views.size(); ++v) {
    if (!use_view[v]) continue;
    const HandEyeView& view = obs.views[v];
    const Eigen::Isometry3d T_flange_base = T_base_flange[v].inverse();
    auto add = [&](const std::vector<Eigen::Vector2d>& dots, const std::vector<bool>& seen,
                   const sensor::PinholeCamera& cam, const Eigen::Isometry3d& T_sensor_cam) {
      for (std::size_t k = 0; k < dots.size(); ++k) {
        if (!dotSeen(seen, k)) continue;
        const DotResidual res(p_plate[k], dots[k], cam, T_flange_base, T_sensor_cam);
        ceres::ResidualBlockId id;
        if (params.estimate_joint_offsets) {
          auto* cost = new ceres::DynamicAutoDiffCostFunction<DotResidualWithOffsets, 8>(
              new DotResidualWithOffsets(res, obs.robot, view.q_rad));
          for (int size : {4, 3, 4, 3}) cost->AddParameterBlock(size);
          cost->AddParameterBlock(static_cast<int>(u.joint_offsets_rad.size()));
          cost->SetNumResiduals(2);
          std::vector<double*> blocks = {u.q_base_plate.coeffs().data(), u.t_base_plate.data(),
                                         u.q_flange_cam.coeffs().data(), u.t_flange_cam.data(),
                                         u.joint_offsets_rad.data()};
          id = problem.AddResidualBlock(cost, makeLoss(params), blocks);
        } else {
          auto* cost = new DotCostAnalytic(res);
          id = problem.AddResidualBlock(cost, makeLoss(params), u.q_base_plate.coeffs().data(), u.t_base_plate.data(),
                                        u.q_flange_cam.coeffs().data(), u.t_flange_cam.data());
        }
        b.residuals.push_back({v, id});
        b.num_residuals += 2;
      }
    };
    add(view.dots_left_px, view.seen_left, obs.camera.left, Eigen::Isometry3d::Identity());
    if (params.use_right_camera && !view.dots_right_px.empty())
      add(view.dots_right_px, view.seen_right, obs.camera.right, T_right_left);
  }
  problem.SetManifold(u.q_base_plate.coeffs().data(), new ceres::EigenQuaternionManifold);
  problem.SetManifold(u.q_flange_cam.coeffs().data(), new ceres::EigenQuaternionManifold);
  return b;
}

void fixJointOffsetGauge(ceres::Problem& problem, Unknowns& u) {
  // Joint 1 moves the whole chain about the base z axis (same as rotating the plate pose), and the
  // last joint rotates about the flange z axis (same as rotating X): hold both at zero.
  const int n = static_cast<int>(u.joint_offsets_rad.size());
  std::vector<int> fixed = {0, n - 1};
  problem.SetManifold(u.joint_offsets_rad.data(), new ceres::SubsetManifold(n, fixed));
}

void solve(ceres::Problem& problem, const HandEyeParams& params, int& iterations) {
  ceres::Solver::Options opt;
  opt.linear_solver_type = ceres::DENSE_QR;
  opt.max_num_iterations = params.max_iterations;
  opt.function_tolerance = 1e-14;
  opt.gradient_tolerance = 1e-14;
  opt.parameter_tolerance = 1e-14;
  opt.num_threads = 1;
  opt.logging_type = ceres::SILENT;
  opt.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(opt, &problem, &summary);
  if (!summary.IsSolutionUsable())
    throw Error(fmt::format("hand-eye: Ceres refinement failed: {}", summary.message), ErrorCode::kDiverged);
  iterations += static_cast<int>(summary.iterations.size());
}

// Raw (non-robust) squared residual sums per view.
std::vector<double> perViewRms(ceres::Problem& problem, const std::vector<ResidualRef>& refs, std::size_t num_views,
                               std::vector<int>& counts, double& ssr) {
  std::vector<double> sum(num_views, 0.0);
  counts.assign(num_views, 0);
  ssr = 0.0;
  for (const ResidualRef& ref : refs) {
    double r[2];
    double cost = 0.0;
    problem.EvaluateResidualBlock(ref.id, false, &cost, r, nullptr);
    const double s = r[0] * r[0] + r[1] * r[1];
    sum[ref.view] += s;
    ssr += s;
    counts[ref.view] += 1;
  }
  std::vector<double> rms(num_views, 0.0);
  for (std::size_t v = 0; v < num_views; ++v)
    if (counts[v] > 0) rms[v] = std::sqrt(sum[v] / counts[v]);
  return rms;
}

// Same RMS for every view (outliers included) straight from the functor, without a problem.
std::vector<double> perViewRmsAll(const HandEyeObservations& obs, const HandEyeParams& params,
                                  const std::vector<Eigen::Isometry3d>& T_base_flange, const Unknowns& u);

}  // namespace

std::vector<Eigen::Vector3d> plateDots(const DotPlate& plate) {
  if (plate.rows < 2 || plate.cols < 2)
    throw Error(fmt::format("plate: {}×{} dots, at least 2×2 needed", plate.rows, plate.cols));
  if (!(plate.spacing_m > 0.0) || !std::isfinite(plate.spacing_m))
    throw Error(fmt::format("plate: spacing_m {} must be > 0", plate.spacing_m));
  std::vector<Eigen::Vector3d> dots;
  dots.reserve(static_cast<std::size_t>(plate.rows * plate.cols));
  for (int r = 0; r < plate.rows; ++r)
    for (int c = 0; c < plate.cols; ++c)
      dots.emplace_back((c - 0.5 * (plate.cols - 1)) * plate.spacing_m, (r - 0.5 * (plate.rows - 1)) * plate.spacing_m,
                        0.0);
  return dots;
}

void validatePlate(const DotPlate& plate) {
  plateDots(plate);
  auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  if (!positive(plate.dot_diameter_m) || !positive(plate.marker_diameter_m))
    throw Error(fmt::format("plate: dot diameters {} m (plain) and {} m (marker) must be > 0", plate.dot_diameter_m,
                            plate.marker_diameter_m));
  if (plate.marker_diameter_m < plate.dot_diameter_m || plate.marker_diameter_m >= plate.spacing_m)
    throw Error(
        fmt::format("plate: marker diameter {} m must lie between the plain dots' {} m and the "
                    "spacing {} m",
                    plate.marker_diameter_m, plate.dot_diameter_m, plate.spacing_m));
  if (!(plate.border_m >= 0.5 * plate.marker_diameter_m) || !std::isfinite(plate.border_m))
    throw Error(fmt::format("plate: border {} m must hold half a marker ({} m)", plate.border_m,
                            0.5 * plate.marker_diameter_m));
  if (plate.code.empty()) return;
  if (plate.code.size() != static_cast<std::size_t>(plate.rows))
    throw Error(fmt::format("plate: code has {} rows, the plate {}", plate.code.size(), plate.rows));
  for (std::size_t r = 0; r < plate.code.size(); ++r) {
    const std::string& row = plate.code[r];
    if (row.size() != static_cast<std::size_t>(plate.cols) || row.find_first_not_of("O.") != std::string::npos)
      throw Error(
          fmt::format("plate: code row {} '{}' must be {} characters of 'O' (marker) and '.'", r, row, plate.cols));
  }
}

void validateObservations(const HandEyeObservations& obs) {
  robot::validateRobotModel(obs.robot);
  validateIntrinsics(obs.camera.left, "left");
  validateIntrinsics(obs.camera.right, "right");
  validatePlate(obs.plate);
  const std::size_t n_dots = plateDots(obs.plate).size();
  if (obs.views.size() < 3) throw Error(fmt::format("hand-eye: {} views given, at least 3 needed", obs.views.size()));
  for (std::size_t v = 0; v < obs.views.size(); ++v) {
    const HandEyeView& view = obs.views[v];
    robot::checkJointLimits(obs.robot, view.q_rad, fmt::format("view {}", v));
    validateDots(view.dots_left_px, view.seen_left, n_dots, v, "left");
    if (!view.dots_right_px.empty()) validateDots(view.dots_right_px, view.seen_right, n_dots, v, "right");
  }
}

Eigen::Isometry3d solveAxXbParkMartin(const std::vector<Eigen::Isometry3d>& T_base_flange,
                                      const std::vector<Eigen::Isometry3d>& T_cam_plate) {
  if (T_base_flange.size() != T_cam_plate.size())
    throw Error(fmt::format("hand-eye: {} flange poses but {} plate poses", T_base_flange.size(), T_cam_plate.size()));
  const std::size_t n = T_base_flange.size();
  if (n < 3) throw Error(fmt::format("hand-eye: {} views given, at least 3 needed", n));

  // From T_base_plate = F_i X C_i = F_j X C_j: A X = X B with A = F_j⁻¹ F_i, B = C_j C_i⁻¹.
  // Park & Martin: log(R_A) = R_X log(R_B), so R_X is the rotation best mapping the β = log R_B onto
  // the α = log R_A; their (MᵀM)^{-1/2}Mᵀ with M = Σ β αᵀ is the polar factor, taken here by SVD.
  std::vector<Eigen::Isometry3d> As, Bs;
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d S_alpha = Eigen::Matrix3d::Zero();
  double max_angle = 0.0;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) {
      const Eigen::Isometry3d A = T_base_flange[j].inverse() * T_base_flange[i];
      const Eigen::Isometry3d B = T_cam_plate[j] * T_cam_plate[i].inverse();
      const Eigen::Vector3d alpha = logRotation(A.linear());
      const Eigen::Vector3d beta = logRotation(B.linear());
      M += alpha * beta.transpose();
      S_alpha += alpha * alpha.transpose();
      max_angle = std::max(max_angle, alpha.norm());
      As.push_back(A);
      Bs.push_back(B);
    }
  if (max_angle < 1.0 / kRadToDeg)
    throw Error(
        fmt::format("hand-eye: the views' flange orientations differ by at most {:.3f}°, "
                    "rotate the flange between views (degenerate)",
                    max_angle * kRadToDeg));
  // The robot's relative rotations are noise-free: if their axes span only a line, X's rotation
  // about that axis and the translation along it are unobservable.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(S_alpha);
  const double s1 = std::sqrt(std::max(eig.eigenvalues()(2), 0.0));
  const double s2 = std::sqrt(std::max(eig.eigenvalues()(1), 0.0));
  if (s2 < 0.02 * s1)
    throw Error(
        fmt::format("hand-eye: the rotation axes of all view pairs are parallel "
                    "(degenerate, spread {:.2e}); rotate about at least two different axes",
                    s2 / s1));
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Eigen::Matrix3d R_X = svd.matrixU() * D * svd.matrixV().transpose();

  // Translation: (R_A − I) t_X = R_X t_B − t_A, stacked over all pairs, least squares.
  Eigen::MatrixXd C(3 * static_cast<Eigen::Index>(As.size()), 3);
  Eigen::VectorXd d(3 * static_cast<Eigen::Index>(As.size()));
  for (std::size_t k = 0; k < As.size(); ++k) {
    const auto r = 3 * static_cast<Eigen::Index>(k);
    C.block<3, 3>(r, 0) = As[k].linear() - Eigen::Matrix3d::Identity();
    d.segment<3>(r) = R_X * Bs[k].translation() - As[k].translation();
  }
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R_X;
  X.translation() = C.colPivHouseholderQr().solve(d);
  return X;
}

namespace {

constexpr double kMToMm = 1000.0;
/// Unknowns of the refinement in the tangent space: X and the plate pose, 6 each.
constexpr int kPoseUnknowns = 12;
/// Joint offsets held at zero (joints 1 and 7, see fixJointOffsetGauge).
constexpr int kFixedJointOffsets = 2;
/// Fewest views the refinement needs once outliers are set aside (as many as Park–Martin needs).
constexpr std::size_t kMinInlierViews = 3;

// Upper median (the middle element, or the upper of the two middle ones).
double median(std::vector<double> a) {
  std::nth_element(a.begin(), a.begin() + static_cast<std::ptrdiff_t>(a.size() / 2), a.end());
  return a[a.size() / 2];
}

// Throws facet::Error naming the bad parameter.
void checkParams(const HandEyeParams& params) {
  if (!(params.loss_scale_px > 0.0))
    throw Error(fmt::format("hand-eye: loss_scale_px {} must be > 0", params.loss_scale_px));
}

// What each view says before any fitting: the flange pose from the kinematics and the plate pose
// in the (left) camera from its dots.
struct ViewPoses {
  std::vector<Eigen::Isometry3d> T_base_flange;
  std::vector<Eigen::Isometry3d> T_cam_plate;
};

ViewPoses viewPoses(const HandEyeObservations& obs) {
  const std::size_t n = obs.views.size();
  const std::vector<Eigen::Vector3d> p_plate = plateDots(obs.plate);
  ViewPoses poses{std::vector<Eigen::Isometry3d>(n), std::vector<Eigen::Isometry3d>(n)};
  for (std::size_t v = 0; v < n; ++v) {
    poses.T_base_flange[v] = robot::forwardKinematics(obs.robot, obs.views[v].q_rad);
    try {
      poses.T_cam_plate[v] =
          estimatePlatePose(obs.camera.left, p_plate, obs.views[v].dots_left_px, obs.views[v].seen_left);
    } catch (const Error& e) {
      throw e.withContext(fmt::format("view {}", v));
    }
  }
  return poses;
}

// Starting point of the refinement: X from the closed form; the plate in the base as the chordal
// mean of the per-view rotations and the per-axis median of the translations (a few corrupted views
// should not move the start); joint offsets zero.
Unknowns startingPoint(const HandEyeObservations& obs, const ViewPoses& poses, const Eigen::Isometry3d& X0) {
  const std::size_t n = obs.views.size();
  Eigen::Matrix3d R_sum = Eigen::Matrix3d::Zero();
  std::vector<double> tx(n), ty(n), tz(n);
  for (std::size_t v = 0; v < n; ++v) {
    const Eigen::Isometry3d P = poses.T_base_flange[v] * X0 * poses.T_cam_plate[v];
    R_sum += P.linear();
    tx[v] = P.translation().x();
    ty[v] = P.translation().y();
    tz[v] = P.translation().z();
  }
  Unknowns u;
  u.q_base_plate = Eigen::Quaterniond(projectToRotation(R_sum));
  u.t_base_plate = Eigen::Vector3d(median(tx), median(ty), median(tz));
  u.q_flange_cam = Eigen::Quaterniond(X0.linear());
  u.t_flange_cam = X0.translation();
  u.joint_offsets_rad.assign(obs.robot.joints.size(), 0.0);
  return u;
}

// Views whose RMS exceeds both outlier_rms_min_px and outlier_rms_factor × the median view RMS;
// they are switched off in `use`.
std::vector<int> flagOutliers(const std::vector<double>& rms, const HandEyeParams& params, std::vector<bool>& use) {
  const double threshold = std::max(params.outlier_rms_min_px, params.outlier_rms_factor * median(rms));
  std::vector<int> outliers;
  for (std::size_t v = 0; v < rms.size(); ++v)
    if (rms[v] > threshold) {
      use[v] = false;
      outliers.push_back(static_cast<int>(v));
    }
  return outliers;
}

// The last problem the refinement solved (inlier views only) and its raw squared residual sum.
struct Refinement {
  BuiltProblem built;
  double ssr_inliers = 0.0;
};

// Ceres refinement of `u`: a robust pass over all views, outlier views flagged, then a pass over
// the inliers only, so that the covariance describes the views that define X. Fills
// result.outlier_views and result.iterations.
Refinement refine(const HandEyeObservations& obs, const HandEyeParams& params,
                  const std::vector<Eigen::Isometry3d>& T_base_flange, Unknowns& u, HandEyeResult& result) {
  const std::size_t n = obs.views.size();
  std::vector<bool> use(n, true);
  auto build = [&]() {
    BuiltProblem b = buildProblem(obs, params, T_base_flange, use, u);
    if (params.estimate_joint_offsets) fixJointOffsetGauge(*b.problem, u);
    return b;
  };
  Refinement out;
  out.built = build();
  solve(*out.built.problem, params, result.iterations);
  std::vector<int> counts;
  double ssr = 0.0;
  const std::vector<double> rms = perViewRms(*out.built.problem, out.built.residuals, n, counts, ssr);
  result.outlier_views = flagOutliers(rms, params, use);
  if (n - result.outlier_views.size() < kMinInlierViews)
    throw Error(fmt::format("hand-eye: {} of {} views flagged as outliers, fewer than {} left",
                            result.outlier_views.size(), n, kMinInlierViews));
  if (!result.outlier_views.empty()) {
    out.built = build();
    solve(*out.built.problem, params, result.iterations);
  }
  std::vector<int> counts_in;
  perViewRms(*out.built.problem, out.built.residuals, n, counts_in, out.ssr_inliers);
  return out;
}

// X, the plate pose and the joint offsets as the result reports them.
void storeEstimate(const Unknowns& u, HandEyeResult& result) {
  result.T_flange_cam = Eigen::Isometry3d::Identity();
  result.T_flange_cam.linear() = u.q_flange_cam.normalized().toRotationMatrix();
  result.T_flange_cam.translation() = u.t_flange_cam;
  result.T_base_plate = Eigen::Isometry3d::Identity();
  result.T_base_plate.linear() = u.q_base_plate.normalized().toRotationMatrix();
  result.T_base_plate.translation() = u.t_base_plate;
  result.joint_offsets_rad = Eigen::Map<const Eigen::VectorXd>(u.joint_offsets_rad.data(),
                                                               static_cast<Eigen::Index>(u.joint_offsets_rad.size()));
}

// Covariance of X for unit residual variance, order (rx, ry, rz, tx, ty, tz) with the rotation as a
// rotation vector; nullopt where Ceres cannot compute it.
std::optional<Eigen::Matrix<double, 6, 6>> unitCovarianceOfX(ceres::Problem& problem, Unknowns& u) {
  double* qx = u.q_flange_cam.coeffs().data();
  double* txp = u.t_flange_cam.data();
  std::vector<std::pair<const double*, const double*>> blocks = {{qx, qx}, {qx, txp}, {txp, txp}};
  // Sparse QR is fast (about 3 ms for 30 views vs 8 ms for dense SVD of the whole Jacobian)
  // but needs full rank; dense SVD with a pseudo-inverse is the fallback for a weak direction.
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::SPARSE_QR;
  co.num_threads = 1;
  auto cov = std::make_unique<ceres::Covariance>(co);
  if (!cov->Compute(blocks, &problem)) {
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = -1;
    cov = std::make_unique<ceres::Covariance>(co);
    if (!cov->Compute(blocks, &problem)) return std::nullopt;
  }
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> c_rr, c_rt, c_tt;
  cov->GetCovarianceBlockInTangentSpace(qx, qx, c_rr.data());
  cov->GetCovarianceBlockInTangentSpace(qx, txp, c_rt.data());
  cov->GetCovarianceBlockInTangentSpace(txp, txp, c_tt.data());
  // Ceres' quaternion tangent δ is half the rotation vector (q_δ = [cos|δ|, sin|δ| δ/|δ|]).
  Eigen::Matrix<double, 6, 6> C6;
  C6.topLeftCorner<3, 3>() = 4.0 * c_rr;
  C6.topRightCorner<3, 3>() = 2.0 * c_rt;
  C6.bottomLeftCorner<3, 3>() = 2.0 * c_rt.transpose();
  C6.bottomRightCorner<3, 3>() = c_tt;
  return C6;
}

// Ceres assumes unit residual variance: scale X's covariance by the residuals' estimated variance
// and report it with its 1-σ bounds.
void storeCovariance(const Refinement& refined, const HandEyeObservations& obs, const HandEyeParams& params,
                     Unknowns& u, HandEyeResult& result) {
  const std::optional<Eigen::Matrix<double, 6, 6>> unit = unitCovarianceOfX(*refined.built.problem, u);
  if (!unit) return;
  const int n_params =
      kPoseUnknowns +
      (params.estimate_joint_offsets ? static_cast<int>(obs.robot.joints.size()) - kFixedJointOffsets : 0);
  const int dof = std::max(1, refined.built.num_residuals - n_params);
  const double sigma2 = refined.ssr_inliers / dof;
  Eigen::Matrix<double, 6, 6> C6 = *unit;
  C6 *= sigma2;
  result.covariance_T_flange_cam = C6;
  for (int k = 0; k < 3; ++k) {
    result.sigma_rot_deg[k] = std::sqrt(std::max(C6(k, k), 0.0)) * kRadToDeg;
    result.sigma_trans_mm[k] = std::sqrt(std::max(C6(3 + k, 3 + k), 0.0)) * kMToMm;
  }
  result.sigma_rot_total_deg = std::sqrt(std::max(C6.topLeftCorner<3, 3>().trace(), 0.0)) * kRadToDeg;
  result.sigma_trans_total_mm = std::sqrt(std::max(C6.bottomRightCorner<3, 3>().trace(), 0.0)) * kMToMm;
  result.covariance_valid = true;
}

}  // namespace

HandEyeResult calibrateHandEye(const HandEyeObservations& obs, const HandEyeParams& params) {
  const auto t0 = std::chrono::steady_clock::now();
  validateObservations(obs);
  checkParams(params);
  const ViewPoses poses = viewPoses(obs);
  HandEyeResult result;
  result.num_views = static_cast<int>(obs.views.size());
  result.T_flange_cam_closed_form = solveAxXbParkMartin(poses.T_base_flange, poses.T_cam_plate);
  Unknowns u = startingPoint(obs, poses, result.T_flange_cam_closed_form);
  const Refinement refined = refine(obs, params, poses.T_base_flange, u, result);
  // RMS per view for every view, outliers included, at the final estimate.
  result.rms_px_per_view = perViewRmsAll(obs, params, poses.T_base_flange, u);
  storeEstimate(u, result);
  const int num_residuals = refined.built.num_residuals;
  result.rms_px = num_residuals > 0 ? std::sqrt(refined.ssr_inliers / (num_residuals / 2)) : 0.0;
  if (params.compute_covariance) storeCovariance(refined, obs, params, u, result);
  result.solve_time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

namespace {

std::vector<double> perViewRmsAll(const HandEyeObservations& obs, const HandEyeParams& params,
                                  const std::vector<Eigen::Isometry3d>& T_base_flange, const Unknowns& u) {
  const std::vector<Eigen::Vector3d> p_plate = plateDots(obs.plate);
  const Eigen::Isometry3d T_right_left = obs.camera.T_left_right.inverse();
  std::vector<double> rms(obs.views.size(), 0.0);
  for (std::size_t v = 0; v < obs.views.size(); ++v) {
    const HandEyeView& view = obs.views[v];
    const Eigen::Isometry3d T_flange_base = T_base_flange[v].inverse();
    double sum = 0.0;
    int count = 0;
    auto add = [&](const std::vector<Eigen::Vector2d>& dots, const std::vector<bool>& seen,
                   const sensor::PinholeCamera& cam, const Eigen::Isometry3d& T_sensor_cam) {
      for (std::size_t k = 0; k < dots.size(); ++k) {
        if (!dotSeen(seen, k)) continue;
        const DotResidual res(p_plate[k], dots[k], cam, T_flange_base, T_sensor_cam);
        double r[2] = {0.0, 0.0};
        bool ok = false;
        if (params.estimate_joint_offsets) {
          const DotResidualWithOffsets with(res, obs.robot, view.q_rad);
          const double* blocks[5] = {u.q_base_plate.coeffs().data(), u.t_base_plate.data(),
                                     u.q_flange_cam.coeffs().data(), u.t_flange_cam.data(), u.joint_offsets_rad.data()};
          ok = with(blocks, r);
        } else {
          ok = res(u.q_base_plate.coeffs().data(), u.t_base_plate.data(), u.q_flange_cam.coeffs().data(),
                   u.t_flange_cam.data(), r);
        }
        // A dot behind the camera counts as an image-sized miss.
        const double s = ok ? r[0] * r[0] + r[1] * r[1] : static_cast<double>(cam.width) * cam.width;
        sum += s;
        ++count;
      }
    };
    add(view.dots_left_px, view.seen_left, obs.camera.left, Eigen::Isometry3d::Identity());
    if (params.use_right_camera && !view.dots_right_px.empty())
      add(view.dots_right_px, view.seen_right, obs.camera.right, T_right_left);
    rms[v] = count > 0 ? std::sqrt(sum / count) : 0.0;
  }
  return rms;
}

}  // namespace

namespace internal {

double dotJacobianMismatch(const HandEyeObservations& obs, const Eigen::Isometry3d& T_flange_cam,
                           const Eigen::Isometry3d& T_base_plate) {
  const std::vector<Eigen::Vector3d> p_plate = plateDots(obs.plate);
  Eigen::Quaterniond q_bp(T_base_plate.linear()), q_fc(T_flange_cam.linear());
  Eigen::Vector3d t_bp = T_base_plate.translation(), t_fc = T_flange_cam.translation();
  const double* params[4] = {q_bp.coeffs().data(), t_bp.data(), q_fc.coeffs().data(), t_fc.data()};
  double worst = 0.0;
  for (const HandEyeView& view : obs.views) {
    const Eigen::Isometry3d T_flange_base = robot::forwardKinematics(obs.robot, view.q_rad).inverse();
    for (std::size_t k = 0; k < view.dots_left_px.size(); ++k) {
      if (!dotSeen(view.seen_left, k)) continue;
      for (int cam = 0; cam < 2; ++cam) {
        const Eigen::Isometry3d T_sensor_cam =
            cam == 0 ? Eigen::Isometry3d::Identity() : obs.camera.T_left_right.inverse();
        const DotResidual res(p_plate[k], view.dots_left_px[k], obs.camera.left, T_flange_base, T_sensor_cam);
        const DotCostAnalytic analytic(res);
        const ceres::AutoDiffCostFunction<DotResidual, 2, 4, 3, 4, 3> autodiff(new DotResidual(res));
        double ra[2], rb[2];
        double ja[4][8], jb[4][8];
        double* pa[4] = {ja[0], ja[1], ja[2], ja[3]};
        double* pb[4] = {jb[0], jb[1], jb[2], jb[3]};
        if (!analytic.Evaluate(params, ra, pa) || !autodiff.Evaluate(params, rb, pb)) return 1e300;
        const int sizes[4] = {4, 3, 4, 3};
        for (int b = 0; b < 4; ++b)
          for (int e = 0; e < 2 * sizes[b]; ++e) worst = std::max(worst, std::abs(ja[b][e] - jb[b][e]));
        worst = std::max({worst, std::abs(ra[0] - rb[0]), std::abs(ra[1] - rb[1])});
      }
    }
  }
  return worst;
}

}  // namespace internal

double rotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * kRadToDeg;
}

double translationErrorMm(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm() * 1000.0;
}

}  // namespace facet::calib
