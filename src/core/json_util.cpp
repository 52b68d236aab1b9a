#include "core/json_util.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fmt/ranges.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "facet/core/error.hpp"
#include "facet/core/fault.hpp"

namespace facet::json {

nlohmann::json readFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot open file", path.string()), ErrorCode::kInvalidFile);
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return nlohmann::json::parse(ss.str());
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for numbers like 1e9999
    throw Error(fmt::format("{}: not valid JSON (truncated?): {}", path.string(), e.what()), ErrorCode::kInvalidFile);
  }
}

nlohmann::json parseText(const std::string& text, const std::string& context) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", context, e.what()), ErrorCode::kInvalidFile);
  }
}

void writeFileAtomic(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (f == nullptr) throw Error(fmt::format("{}: cannot write file", tmp.string()), ErrorCode::kInvalidFile);
    fault::killPoint(path.c_str());  // step 1: the temporary file opened, empty
    const std::size_t half = text.size() / 2;
    bool ok = std::fwrite(text.data(), 1, half, f) == half && std::fflush(f) == 0;
    fault::killPoint(path.c_str());  // step 2: half of it written
    ok = ok && std::fwrite(text.data() + half, 1, text.size() - half, f) == text.size() - half && std::fflush(f) == 0 &&
         ::fsync(fileno(f)) == 0 && !fault::tripWrite(fault::Site::kFileWrite, path.c_str());
    std::fclose(f);
    if (!ok) {
      std::filesystem::remove(tmp);
      throw Error(fmt::format("{}: write failed (disk full?)", tmp.string()), ErrorCode::kInvalidFile);
    }
    fault::killPoint(path.c_str());  // step 3: all of it written and synced, not yet in place
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw Error(fmt::format("{}: cannot replace file: {}", path.string(), ec.message()), ErrorCode::kInvalidFile);
  fault::killPoint(path.c_str());  // step 4: in place
  // The rename is durable once the folder is on disk too (power loss, not only a crash).
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  if (const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY); fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

std::int64_t integer(const nlohmann::json& v, std::int64_t lo, std::int64_t hi, const std::string& what) {
  const bool in_range = v.is_number_unsigned()
                            ? v.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::max<std::int64_t>(hi, 0)) &&
                                  static_cast<std::int64_t>(v.get<std::uint64_t>()) >= lo
                        : v.is_number_integer() ? v.get<std::int64_t>() >= lo && v.get<std::int64_t>() <= hi
                                                : false;
  if (!in_range)
    throw Error(fmt::format("{} must be an integer from {} to {} (got {})", what, lo, hi, v.dump().substr(0, 40)),
                ErrorCode::kInvalidFile);
  return v.is_number_unsigned() ? static_cast<std::int64_t>(v.get<std::uint64_t>()) : v.get<std::int64_t>();
}

const nlohmann::json& field(const nlohmann::json& j, const char* key, const std::string& context) {
  if (!j.is_object()) throw Error(fmt::format("{}: expected an object", context), ErrorCode::kInvalidFile);
  auto it = j.find(key);
  if (it == j.end()) throw Error(fmt::format("{}: missing field '{}'", context, key), ErrorCode::kInvalidFile);
  return *it;
}

void expectKeys(const nlohmann::json& j, std::span<const char* const> keys, const std::string& context) {
  if (!j.is_object()) throw Error(fmt::format("{}: expected an object", context), ErrorCode::kInvalidFile);
  for (const auto& item : j.items()) {
    if (std::none_of(keys.begin(), keys.end(), [&](const char* k) { return item.key() == k; })) {
      throw Error(fmt::format("{}: unknown key '{}' (known: {})", context, item.key(), fmt::join(keys, ", ")),
                  ErrorCode::kInvalidFile);
    }
  }
}

double numberOr(const nlohmann::json& j, const char* key, double fallback, const std::string& context) {
  const auto it = j.find(key);
  if (it == j.end()) return fallback;
  if (!it->is_number()) throw Error(fmt::format("{}: '{}' must be a number", context, key), ErrorCode::kInvalidFile);
  return it->get<double>();
}

double numberIn(const nlohmann::json& j, const char* key, double fallback, double lo, double hi, bool open_lo,
                const std::string& context) {
  const double v = numberOr(j, key, fallback, context);
  if (!std::isfinite(v) || v < lo || (open_lo && v == lo) || v > hi) {
    throw Error(fmt::format("{}: '{}' is {}, outside {}{}, {}]", context, key, v, open_lo ? "(" : "[", lo, hi),
                ErrorCode::kInvalidFile);
  }
  return v;
}

bool booleanOr(const nlohmann::json& j, const char* key, bool fallback, const std::string& context) {
  const auto it = j.find(key);
  if (it == j.end()) return fallback;
  if (!it->is_boolean())
    throw Error(fmt::format("{}: '{}' must be true or false", context, key), ErrorCode::kInvalidFile);
  return it->get<bool>();
}

Eigen::Vector3d toVector3(const nlohmann::json& j, const std::string& context) {
  if (!j.is_array() || j.size() != 3)
    throw Error(fmt::format("{}: expected an array of 3 numbers", context), ErrorCode::kInvalidFile);
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!j[static_cast<std::size_t>(i)].is_number())
      throw Error(fmt::format("{}: expected numbers", context), ErrorCode::kInvalidFile);
    v[i] = j[static_cast<std::size_t>(i)].get<double>();
  }
  return v;
}

nlohmann::json fromVector3(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

Eigen::Isometry3d toPose(const nlohmann::json& j, const std::string& context) {
  if (!j.is_array() || j.size() != 4)
    throw Error(fmt::format("{}: expected a 4 x 4 array", context), ErrorCode::kInvalidFile);
  Eigen::Matrix4d m;
  for (std::size_t r = 0; r < 4; ++r) {
    if (!j[r].is_array() || j[r].size() != 4)
      throw Error(fmt::format("{}: row {} is not 4 numbers", context, r), ErrorCode::kInvalidFile);
    for (std::size_t c = 0; c < 4; ++c) {
      if (!j[r][c].is_number())
        throw Error(fmt::format("{}: entry ({}, {}) is not a number", context, r, c), ErrorCode::kInvalidFile);
      m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = j[r][c].get<double>();
    }
  }
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  if (!m.allFinite() || !(R.transpose() * R).isIdentity(1e-6) || R.determinant() < 0 ||
      !m.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1))) {
    throw Error(fmt::format("{}: not a rigid transform (rotation must be orthonormal, last row 0 0 0 1)", context),
                ErrorCode::kInvalidFile);
  }
  Eigen::Isometry3d T;
  T.matrix() = m;
  return T;
}

// Accepts the nested 4 × 4 form and a flat row-major list of 16.
Eigen::Isometry3d poseFromJson(const nlohmann::json& a, const std::string& where) {
  nlohmann::json flat = nlohmann::json::array();
  if (a.is_array() && a.size() == 4 &&
      std::all_of(a.begin(), a.end(), [](const nlohmann::json& r) { return r.is_array() && r.size() == 4; })) {
    for (const nlohmann::json& row : a)
      for (const nlohmann::json& v : row) flat.push_back(v);
  } else if (a.is_array() && a.size() == 16) {
    flat = a;
  } else {
    throw Error(fmt::format("{}: pose must be a 4 × 4 row-major array", where), ErrorCode::kInvalidFile);
  }
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) {
      const nlohmann::json& v = flat[static_cast<std::size_t>(4 * r + c)];
      if (!v.is_number())
        throw Error(fmt::format("{}: pose entry {} is not a number", where, 4 * r + c), ErrorCode::kInvalidFile);
      m(r, c) = v.get<double>();
    }
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0 ||
      (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
    throw Error(fmt::format("{}: pose is not a rigid transform", where), ErrorCode::kInvalidFile);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  // Re-orthonormalise what 17 printed digits leave.
  T.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  T.translation() = m.topRightCorner<3, 1>();
  return T;
}

nlohmann::json fromPose(const Eigen::Isometry3d& T) {
  nlohmann::json j = nlohmann::json::array();
  for (Eigen::Index r = 0; r < 4; ++r) {
    j.push_back({T.matrix()(r, 0), T.matrix()(r, 1), T.matrix()(r, 2), T.matrix()(r, 3)});
  }
  return j;
}

}  // namespace facet::json
