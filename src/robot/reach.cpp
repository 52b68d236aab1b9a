// Reachable camera poses: LWR 4 forward kinematics with hand-eye X, and a damped least-squares
// solver for "camera at eye, looking at target" with the roll left free.
#include "facet/robot/reach.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "core/file_error.hpp"
#include "core/json_util.hpp"
#include "facet/core/error.hpp"

namespace facet::robot {

Eigen::Isometry3d nominalFlangeCam() {
  constexpr double kDeg = std::numbers::pi / 180.0;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = (Eigen::AngleAxisd(90.0 * kDeg, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(-8.0 * kDeg, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  X.translation() = Eigen::Vector3d(0.070, 0.0, 0.045);
  return X;
}

Eigen::Isometry3d loadHandEye(const std::string& path) {
  return core::asFileError([&] {
    const nlohmann::json j = json::readFile(path);
    const std::string where = fmt::format("hand-eye result '{}'", path);
    return json::poseFromJson(json::field(j, "T_flange_cam", where), where + ", T_flange_cam");
  });
}

RobotSetup loadRobotSetup(const std::filesystem::path& calib_dir) {
  RobotSetup s;
  s.T_flange_cam = nominalFlangeCam();
  const auto robot_file = calib_dir / "kuka_lwr4.json";
  const auto hand_eye_file = calib_dir / "hand_eye.json";
  if (std::filesystem::exists(robot_file)) {
    s.robot = loadRobotModel(robot_file.string());
    s.robot_file = robot_file.string();
  }
  if (std::filesystem::exists(hand_eye_file)) {
    s.T_flange_cam = loadHandEye(hand_eye_file.string());
    s.hand_eye_file = hand_eye_file.string();
  }
  return s;
}

namespace {

Eigen::Isometry3d cameraPose(const RobotSetup& s, const Eigen::VectorXd& q) {
  return s.T_world_base * forwardKinematics(s.robot, q) * s.T_flange_cam;
}

double rollAbout(const Eigen::Isometry3d& reached, const Eigen::Isometry3d& asked) {
  const Eigen::Vector3d xa = asked.linear().col(0), ya = asked.linear().col(1);
  const Eigen::Vector3d xr = reached.linear().col(0);
  return std::atan2(xr.dot(ya), xr.dot(xa));
}

// Whether the arm can possibly put the camera at `eye` looking at `target`, checked before the
// inverse kinematics, which tries every roll about the axis before it gives up (~70 ms per pose in
// release, seconds under the sanitizers). For a 7-joint arm with a spherical wrist (all a = 0, like
// the LWR 4): for some roll, the wrist centre (the flange less the last link) lies between the
// elbow's nearest and farthest reach of the shoulder. For other arms: the eye within the links laid
// end to end. A necessary condition only: what passes still goes through the solver.
bool mayReach(const RobotSetup& robot, const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const auto& j = robot.robot.joints;
  if (j.empty()) return false;
  const Eigen::Vector3d shoulder = robot.T_world_base * Eigen::Vector3d(0.0, 0.0, j[0].d_m);
  const bool spherical =
      j.size() == 7 && std::all_of(j.begin(), j.end(), [](const DhJoint& d) { return d.a_m == 0.0; });
  if (!spherical) {
    double reach = robot.T_flange_cam.translation().norm();
    for (std::size_t i = 1; i < j.size(); ++i) reach += std::abs(j[i].a_m) + std::abs(j[i].d_m);
    return (eye - shoulder).norm() <= reach;
  }
  const double upper = std::abs(j[2].d_m), fore = std::abs(j[4].d_m), hand = j[6].d_m;
  // The elbow (joint 4) bends at most to its limit: the wrist is at least this far from the shoulder.
  const double bend = std::max(std::abs(j[3].q_min_rad), std::abs(j[3].q_max_rad));
  const double nearest =
      std::sqrt(std::max(0.0, upper * upper + fore * fore - 2.0 * upper * fore * std::cos(std::numbers::pi - bend)));
  const Eigen::Isometry3d X_inv = robot.T_flange_cam.inverse();
  const Eigen::Isometry3d asked = sensor::lookAt(eye, target);
  for (int k = 0; k < 24; ++k) {
    const Eigen::Isometry3d cam =
        asked * Eigen::AngleAxisd(2.0 * std::numbers::pi * k / 24.0, Eigen::Vector3d::UnitZ());
    const Eigen::Isometry3d flange = robot.T_world_base.inverse() * cam * X_inv;
    const Eigen::Vector3d wrist = robot.T_world_base * (flange.translation() - hand * flange.linear().col(2));
    const double r = (wrist - shoulder).norm();
    if (r >= nearest - 0.02 && r <= upper + fore + 0.02) return true;  // 2 cm: roll samples 15° apart
  }
  return false;
}

// The error of a pose the arm cannot reach.
Error unreachable(const RobotSetup& s, const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                  const std::string& context) {
  return Error(
      fmt::format("{}: the LWR 4 at ({:.2f}, {:.2f}, {:.2f}) cannot put the camera at ({:.3f}, {:.3f}, {:.3f}) "
                  "looking at ({:.3f}, {:.3f}, {:.3f}) within its joint limits",
                  context, s.T_world_base.translation().x(), s.T_world_base.translation().y(),
                  s.T_world_base.translation().z(), eye.x(), eye.y(), eye.z(), target.x(), target.y(), target.z()));
}

}  // namespace

ReachedView viewFromJoints(const RobotSetup& robot, const Eigen::VectorXd& q_rad) {
  checkJointLimits(robot.robot, q_rad, "view");
  ReachedView v;
  v.q_rad = q_rad;
  v.T_world_cam = cameraPose(robot, q_rad);
  if (v.T_world_cam.translation().z() < robot.min_camera_height_m)
    throw Error(fmt::format("view: camera {:.3f} m above the table, below the {:.2f} m collision margin",
                            v.T_world_cam.translation().z(), robot.min_camera_height_m));
  return v;
}

ReachedView reachView(const RobotSetup& s, const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                      const std::string& context) {
  if (!eye.allFinite() || !target.allFinite() || (target - eye).norm() < 1e-3)
    throw Error(fmt::format("{}: eye and target must be finite and apart", context));
  if (eye.z() < s.min_camera_height_m)
    throw Error(fmt::format("{}: eye {:.3f} m above the table, below the {:.2f} m collision margin", context, eye.z(),
                            s.min_camera_height_m));
  const Eigen::Isometry3d asked = lookAt(eye, target);
  if (!mayReach(s, eye, target)) throw unreachable(s, eye, target, context);
  const Eigen::Vector3d axis = asked.linear().col(2);
  const std::size_t dof = s.robot.joints.size();
  const Eigen::Vector3d eye_base = s.T_world_base.inverse() * eye;
  const double yaw = std::atan2(eye_base.y(), eye_base.x());
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> jitter(-0.6, 0.6);

  auto clampq = [&](Eigen::VectorXd& q) {
    for (std::size_t i = 0; i < dof; ++i) {
      const auto& J = s.robot.joints[i];
      const Eigen::Index k = static_cast<Eigen::Index>(i);
      q(k) = std::clamp(q(k), J.q_min_rad + 1e-6, J.q_max_rad - 1e-6);
    }
  };
  // Full-pose damped least squares, first for the upright image (roll 0), then for rolls further
  // from it: the first roll the arm reaches wins, so images stay as upright as the arm allows.
  auto poseError = [&](const Eigen::VectorXd& q, const Eigen::Isometry3d& goal) {
    const Eigen::Isometry3d T = cameraPose(s, q);
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = goal.translation() - T.translation();
    const Eigen::AngleAxisd aa(goal.linear() * T.linear().transpose());
    e.tail<3>() = 0.3 * aa.angle() * aa.axis();  // 0.3 m lever: 1 mrad weighs like 0.3 mm
    return e;
  };
  std::optional<ReachedView> best;
  const double rolls_deg[] = {0, 20, -20, 45, -45, 70, -70, 90, -90, 120, -120, 150, -150, 180};
  for (double roll_deg : rolls_deg) {
    const double roll = roll_deg * std::numbers::pi / 180.0;
    Eigen::Isometry3d goal = asked;
    goal.linear() = asked.linear() * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    for (int attempt = 0; attempt < 6 && !best; ++attempt) {
      Eigen::VectorXd q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(dof));
      if (dof == 7) {
        const double base = (attempt % 2 == 0) ? yaw : yaw + std::numbers::pi;
        q << base, 0.6, 0.0, -1.3, 0.0, 0.9, 0.0;
        if (attempt % 2 == 1) {
          q(1) = -0.6;
          q(3) = 1.3;
          q(5) = -0.9;
        }
        if (attempt >= 2) {
          for (Eigen::Index i = 0; i < q.size(); ++i) q(i) += jitter(rng);
        }
      }
      clampq(q);
      double lambda = 0.05;
      // The iteration's vectors are allocated once: the loop runs up to 200 times for each of up to
      // 84 starts, and an unreachable candidate view runs them all.
      Eigen::MatrixXd J(6, q.size());
      Eigen::VectorXd qh(q.size()), dq(q.size()), qn(q.size());
      for (int it = 0; it < 200; ++it) {
        const Eigen::Matrix<double, 6, 1> e = poseError(q, goal);
        if (e.norm() < 1e-6) break;
        for (Eigen::Index i = 0; i < q.size(); ++i) {
          qh = q;
          qh(i) += 1e-6;
          J.col(i) = (e - poseError(qh, goal)) / 1e-6;  // d(pose)/dq = -d(error)/dq
        }
        const Eigen::Matrix<double, 6, 6> A =
            J * J.transpose() + lambda * lambda * Eigen::Matrix<double, 6, 6>::Identity();
        const Eigen::Matrix<double, 6, 1> x = A.ldlt().solve(e);
        dq.noalias() = J.transpose() * x;
        const double step = dq.cwiseAbs().maxCoeff();
        if (step > 0.2) dq *= 0.2 / step;
        qn = q + dq;
        clampq(qn);
        if (poseError(qn, goal).norm() < e.norm()) {
          q = qn;
          lambda = std::max(1e-4, lambda * 0.5);
        } else {
          lambda = std::min(1.0, lambda * 4.0);
        }
      }
      const Eigen::Isometry3d T = cameraPose(s, q);
      const double pos_err = (T.translation() - eye).norm();
      const double ang_err = std::acos(std::clamp(T.linear().col(2).dot(axis), -1.0, 1.0));
      if (pos_err < 1e-3 && ang_err < 0.2 * std::numbers::pi / 180.0)
        best = ReachedView{q, T, pos_err, ang_err, rollAbout(T, asked)};
    }
    if (best) break;
  }
  if (!best) throw unreachable(s, eye, target, context);
  return *best;
}

}  // namespace facet::robot
