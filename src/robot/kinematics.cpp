#include "facet/robot/kinematics.hpp"

#include "robot/dh.hpp"
#include "core/file_error.hpp"
#include "core/json_util.hpp"
#include "facet/core/error.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <numbers>

namespace facet::robot {

RobotModel lwr4Nominal() {
  constexpr double kPi = std::numbers::pi;
  constexpr double kLim170 = 170.0 * kPi / 180.0;
  constexpr double kLim120 = 120.0 * kPi / 180.0;
  const double d[7] = {0.3105, 0.0, 0.40, 0.0, 0.39, 0.0, 0.078};
  const double alpha[7] = {kPi / 2, -kPi / 2, -kPi / 2, kPi / 2, kPi / 2, -kPi / 2, 0.0};
  RobotModel robot;
  robot.name = "KUKA LWR 4";
  for (int i = 0; i < 7; ++i) {
    DhJoint j;
    j.d_m = d[i];
    j.alpha_rad = alpha[i];
    const double lim = (i % 2 == 0) ? kLim170 : kLim120;
    j.q_min_rad = -lim;
    j.q_max_rad = lim;
    robot.joints.push_back(j);
  }
  return robot;
}

void validateRobotModel(const RobotModel& robot) {
  if (robot.joints.empty()) throw Error(fmt::format("robot '{}': no joints", robot.name));
  for (std::size_t i = 0; i < robot.joints.size(); ++i) {
    const DhJoint& j = robot.joints[i];
    if (!std::isfinite(j.a_m) || !std::isfinite(j.d_m) || !std::isfinite(j.alpha_rad) ||
        !std::isfinite(j.theta_offset_rad))
      throw Error(fmt::format("robot '{}': joint {} has a non-finite DH value", robot.name, i + 1));
    if (!(j.q_min_rad < j.q_max_rad))
      throw Error(fmt::format("robot '{}': joint {} limits [{}, {}] rad are empty", robot.name, i + 1, j.q_min_rad,
                              j.q_max_rad));
  }
}

Eigen::Isometry3d forwardKinematics(const RobotModel& robot, const Eigen::VectorXd& q_rad) {
  if (static_cast<std::size_t>(q_rad.size()) != robot.joints.size())
    throw Error(fmt::format("forward kinematics: {} joint angles given, robot '{}' has {} joints", q_rad.size(),
                            robot.name, robot.joints.size()));
  return forwardKinematicsT<double>(robot, q_rad, nullptr);
}

void checkJointLimits(const RobotModel& robot, const Eigen::VectorXd& q_rad, const std::string& context) {
  const std::string prefix = context.empty() ? std::string() : context + ": ";
  if (static_cast<std::size_t>(q_rad.size()) != robot.joints.size())
    throw Error(fmt::format("{}{} joint angles given, robot '{}' has {} joints", prefix, q_rad.size(), robot.name,
                            robot.joints.size()));
  for (std::size_t i = 0; i < robot.joints.size(); ++i) {
    const double q = q_rad[static_cast<Eigen::Index>(i)];
    const DhJoint& j = robot.joints[i];
    if (!std::isfinite(q)) throw Error(fmt::format("{}joint {} angle is not finite", prefix, i + 1));
    if (q < j.q_min_rad || q > j.q_max_rad) {
      if (std::abs(j.q_min_rad + j.q_max_rad) < 1e-12)
        throw Error(fmt::format("{}joint {} angle {:.3f} rad outside limit ±{:.3f}", prefix, i + 1, q, j.q_max_rad));
      throw Error(fmt::format("{}joint {} angle {:.3f} rad outside limits [{:.3f}, {:.3f}]", prefix, i + 1, q,
                              j.q_min_rad, j.q_max_rad));
    }
  }
}

namespace {

double number(const nlohmann::json& obj, const char* key, const std::string& where) {
  if (!obj.contains(key)) throw Error(fmt::format("{}: missing '{}'", where, key));
  if (!obj[key].is_number()) throw Error(fmt::format("{}: '{}' is not a number", where, key));
  return obj[key].get<double>();
}

RobotModel readRobotModel(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("robot model: cannot open '{}'", path));
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("robot model '{}': invalid JSON: {}", path, e.what()));
  }
  if (j.contains("convention") && j["convention"] != "dh_standard")
    throw Error(fmt::format("robot model '{}': convention must be 'dh_standard'", path));
  if (!j.contains("joints") || !j["joints"].is_array())
    throw Error(fmt::format("robot model '{}': missing 'joints' array", path));
  RobotModel robot;
  robot.name = j.value("name", std::string("unnamed"));
  std::size_t k = 0;
  for (const auto& jj : j["joints"]) {
    const std::string where = fmt::format("robot model '{}', joint {}", path, ++k);
    DhJoint d;
    d.a_m = number(jj, "a_m", where);
    d.d_m = number(jj, "d_m", where);
    d.alpha_rad = number(jj, "alpha_rad", where);
    d.theta_offset_rad = jj.contains("theta_offset_rad") ? number(jj, "theta_offset_rad", where) : 0.0;
    d.q_min_rad = number(jj, "q_min_rad", where);
    d.q_max_rad = number(jj, "q_max_rad", where);
    robot.joints.push_back(d);
  }
  validateRobotModel(robot);
  return robot;
}

}  // namespace

RobotModel loadRobotModel(const std::string& path) {
  return core::asFileError([&] { return readRobotModel(path); });
}

void saveRobotModel(const RobotModel& robot, const std::string& path) {
  nlohmann::json j;
  j["name"] = robot.name;
  j["convention"] = "dh_standard";
  j["joints"] = nlohmann::json::array();
  for (const DhJoint& d : robot.joints)
    j["joints"].push_back({{"a_m", d.a_m},
                           {"d_m", d.d_m},
                           {"alpha_rad", d.alpha_rad},
                           {"theta_offset_rad", d.theta_offset_rad},
                           {"q_min_rad", d.q_min_rad},
                           {"q_max_rad", d.q_max_rad}});
  facet::json::writeFileAtomic(path, j.dump(2) + "\n");
}

}  // namespace facet::robot
