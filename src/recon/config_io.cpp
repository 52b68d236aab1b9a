// Intrinsics, pose and table files for reconstruction.
#include <fmt/format.h>

#include <Eigen/Dense>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/json_util.hpp"
#include "facet/core/error.hpp"
#include "facet/recon/io.hpp"

namespace facet::recon {
namespace {

std::vector<double> readNumbers(const std::filesystem::path& path, const char* what) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("{}: cannot open the {} file", path.string(), what), ErrorCode::kInvalidFile);
  std::vector<double> values;
  std::string token;
  while (in >> token) {
    try {
      std::size_t used = 0;
      values.push_back(std::stod(token, &used));
      if (used != token.size()) throw std::invalid_argument(token);
    } catch (const std::exception&) {
      throw Error(fmt::format("{}: {} file holds '{}', which is not a number", path.string(), what, token),
                  ErrorCode::kInvalidFile);
    }
    // stod reads "inf" and "nan" too: no file value of ours may be either.
    if (!std::isfinite(values.back())) {
      throw Error(fmt::format("{}: {} file holds '{}', which is not a finite number", path.string(), what, token),
                  ErrorCode::kInvalidFile);
    }
  }
  return values;
}

sensor::PinholeCamera fromMatrix(const std::vector<double>& k, const std::string& where) {
  if (k.size() != 9) {
    throw Error(fmt::format("{}: K needs 9 numbers (3 x 3), got {}", where, k.size()), ErrorCode::kInvalidFile);
  }
  if (std::abs(k[1]) > 1e-9 || std::abs(k[3]) > 1e-9 || std::abs(k[6]) > 1e-9 || std::abs(k[7]) > 1e-9 ||
      std::abs(k[8] - 1.0) > 1e-9) {
    throw Error(fmt::format("{}: K must be [fx 0 cx; 0 fy cy; 0 0 1]", where), ErrorCode::kInvalidFile);
  }
  if (!(k[0] > 0) || !(k[4] > 0)) {
    throw Error(fmt::format("{}: K has a non-positive focal length", where), ErrorCode::kInvalidFile);
  }
  return {.fx = k[0], .fy = k[4], .cx = k[2], .cy = k[5]};  // size: from the image it is used with
}

}  // namespace

sensor::PinholeCamera loadIntrinsics(const std::filesystem::path& path) {
  const std::string name = path.string();
  if (path.extension() == ".json") {
    const nlohmann::json root = json::readFile(path);
    const nlohmann::json& j = root.contains("intrinsics") ? root["intrinsics"] : root;
    sensor::PinholeCamera K;
    try {
      if (j.contains("K")) {
        std::vector<double> k;
        for (const auto& row : j["K"]) {
          if (row.is_array()) {
            for (const auto& x : row) k.push_back(x.get<double>());
          } else {
            k.push_back(row.get<double>());
          }
        }
        K = fromMatrix(k, name);
      } else {
        K.fx = json::field(j, "fx", name).get<double>();
        K.fy = json::field(j, "fy", name).get<double>();
        K.cx = json::field(j, "cx", name).get<double>();
        K.cy = json::field(j, "cy", name).get<double>();
        if (!(K.fx > 0) || !(K.fy > 0)) {
          throw Error(fmt::format("{}: fx and fy must be positive", name), ErrorCode::kInvalidFile);
        }
      }
      if (j.contains("width")) K.width = static_cast<int>(json::integer(j["width"], 1, 1 << 16, name + ": width"));
      if (j.contains("height")) K.height = static_cast<int>(json::integer(j["height"], 1, 1 << 16, name + ": height"));
    } catch (const nlohmann::json::exception& e) {
      throw Error(fmt::format("{}: bad intrinsics: {}", name, e.what()), ErrorCode::kInvalidFile);
    }
    return K;
  }
  return fromMatrix(readNumbers(path, "intrinsics"), name);
}

Eigen::Isometry3d loadPoseTxt(const std::filesystem::path& path) {
  const std::vector<double> v = readNumbers(path, "pose");
  if (v.size() != 16) {
    throw Error(fmt::format("{}: a pose needs 16 numbers (4 lines of 4), got {}", path.string(), v.size()),
                ErrorCode::kInvalidFile);
  }
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) M(r, c) = v[static_cast<std::size_t>(4 * r + c)];
  }
  Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-4 || R.determinant() < 0 ||
      (M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9 || !M.allFinite()) {
    throw Error(fmt::format("{}: pose T_world_cam is not a rigid transform (rotation not orthonormal or last row "
                            "not 0 0 0 1)",
                            path.string()),
                ErrorCode::kInvalidFile);
  }
  // A rotation printed with few digits is accepted here but would fail sensor::checkRigid (1e-6) in
  // integrate and the projector: it becomes the nearest rotation.
  if (!(R.transpose() * R).isIdentity(1e-6)) {
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
    R = svd.matrixU() * svd.matrixV().transpose();
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

TableConfig loadTableConfig(const std::filesystem::path& path) {
  const std::string name = path.string();
  const nlohmann::json j = json::readFile(path);
  TableConfig t;
  try {
    const nlohmann::json& plane = json::field(j, "plane", name);
    t.plane_world.normal = json::toVector3(json::field(plane, "normal", name + ": plane"), name + ": plane.normal");
    const double length = t.plane_world.normal.stableNorm();  // norm() overflows for [1e308, 1e308, 0]
    if (!(length > 1e-9)) throw Error(fmt::format("{}: plane.normal is zero", name), ErrorCode::kInvalidFile);
    t.plane_world.normal /= length;
    t.plane_world.offset_m = json::field(plane, "offset_m", name + ": plane").get<double>();
    for (const auto& p : json::field(j, "extent", name))
      t.extent_world.push_back(json::toVector3(p, name + ": extent"));
    if (t.extent_world.size() < 3) {
      throw Error(fmt::format("{}: extent needs at least 3 points", name), ErrorCode::kInvalidFile);
    }
    t.normal_tol_rad = j.value("normal_tol_rad", t.normal_tol_rad);
    t.offset_tol_m = j.value("offset_tol_m", t.offset_tol_m);
    if (!(t.normal_tol_rad >= 0) || !(t.offset_tol_m >= 0)) {
      throw Error(fmt::format("{}: normal_tol_rad and offset_tol_m must not be negative", name),
                  ErrorCode::kInvalidFile);
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: bad table config: {}", name, e.what()), ErrorCode::kInvalidFile);
  }
  return t;
}

}  // namespace facet::recon
