// Python and NumPy values into facet's types and back: see convert.hpp.
#include "convert.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstring>
#include <span>

#include "facet/core/error.hpp"
#include "facet/sensor/camera.hpp"

namespace facet::python {

nlohmann::json toJson(py::handle value, const std::string& what) {
  if (value.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(value)) return value.cast<bool>();
  if (py::isinstance<py::int_>(value)) return value.cast<long long>();
  if (py::isinstance<py::float_>(value)) return value.cast<double>();
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  if (py::isinstance<py::dict>(value)) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& [k, v] : value.cast<py::dict>()) {
      if (!py::isinstance<py::str>(k)) throw Error(fmt::format("{}: a key that is not a string", what));
      const std::string key = k.cast<std::string>();
      j[key] = toJson(v, what + "." + key);
    }
    return j;
  }
  if (py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value)) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& v : value) j.push_back(toJson(v, what + "[]"));
    return j;
  }
  if (py::isinstance<py::array>(value)) return toJson(value.attr("tolist")(), what);
  throw Error(fmt::format("{}: a {} cannot be a JSON value (dict, list, str, number, bool or None)", what,
                          py::str(value.get_type().attr("__name__")).cast<std::string>()));
}

py::object fromJson(const nlohmann::json& value) {
  switch (value.type()) {
    case nlohmann::json::value_t::null:
      return py::none();
    case nlohmann::json::value_t::boolean:
      return py::bool_(value.get<bool>());
    case nlohmann::json::value_t::number_integer:
      return py::int_(value.get<long long>());
    case nlohmann::json::value_t::number_unsigned:
      return py::int_(value.get<unsigned long long>());
    case nlohmann::json::value_t::number_float:
      return py::float_(value.get<double>());
    case nlohmann::json::value_t::string:
      return py::str(value.get<std::string>());
    case nlohmann::json::value_t::array: {
      py::list out;
      for (const auto& v : value) out.append(fromJson(v));
      return out;
    }
    case nlohmann::json::value_t::object: {
      py::dict out;
      for (const auto& [k, v] : value.items()) out[py::str(k)] = fromJson(v);
      return out;
    }
    default:
      return py::none();
  }
}

Eigen::Isometry3d poseFromArray(py::handle array, const std::string& what) {
  if (array.is_none()) throw Error(fmt::format("{}: a 4 x 4 pose is required", what));
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(array);  // empty if not
  if (!a || a.ndim() != 2 || a.shape(0) != 4 || a.shape(1) != 4) {
    throw Error(fmt::format("{}: expected a 4 x 4 array of numbers", what));
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.matrix() = Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(a.data());
  if (!T.matrix().allFinite()) throw Error(fmt::format("{}: not finite (NaN or infinity)", what));
  sensor::checkRigid(T, what.c_str());
  return T;
}

py::array_t<double> poseToArray(const Eigen::Isometry3d& T) {
  py::array_t<double> a({4, 4});
  auto m = a.mutable_unchecked<2>();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m(r, c) = T.matrix()(r, c);
  }
  return a;
}

py::array_t<double> vectorToArray(const Eigen::VectorXd& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  std::memcpy(a.mutable_data(), v.data(), sizeof(double) * static_cast<std::size_t>(v.size()));
  return a;
}

py::array_t<double> pointsToArray(const std::vector<Eigen::Vector3d>& points) {
  py::array_t<double> a({static_cast<py::ssize_t>(points.size()), py::ssize_t{3}});
  auto m = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < points.size(); ++i) {
    for (int k = 0; k < 3; ++k) m(static_cast<py::ssize_t>(i), k) = points[i][k];
  }
  return a;
}

namespace {

// The array's shape as "480 x 640" for messages.
std::string shapeText(const py::array& a) {
  std::string s;
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? " x " : "") + std::to_string(a.shape(i));
  return s.empty() ? "a scalar" : s;
}

py::array checkedArray(const py::object& value, const char* what, int ndim, const sensor::PinholeCamera& camera) {
  if (!py::isinstance<py::array>(value)) throw Error(fmt::format("{}: expected a NumPy array", what));
  py::array a = value.cast<py::array>();
  if (a.ndim() != ndim || a.shape(0) != camera.height || a.shape(1) != camera.width || (ndim == 3 && a.shape(2) != 3)) {
    throw Error(fmt::format("{}: the array is {}, the camera needs {} x {}{}", what, shapeText(a), camera.height,
                            camera.width, ndim == 3 ? " x 3" : ""));
  }
  if (!(a.flags() & py::array::c_style)) {
    throw Error(fmt::format("{}: the array is not C-contiguous (numpy.ascontiguousarray makes a copy that is)", what));
  }
  return a;
}

}  // namespace

Measurement measurementFromArrays(const py::object& depth, const py::object& cloud, const sensor::PinholeCamera& camera,
                                  double depth_scale_m) {
  if (depth.is_none() == cloud.is_none()) throw Error("give exactly one of depth= and cloud=");
  Measurement m;
  m.width = camera.width;
  m.height = camera.height;
  m.depth_scale_m = depth_scale_m;
  if (!cloud.is_none()) {
    const py::array a = checkedArray(cloud, "cloud", 3, camera);
    if (!a.dtype().is(py::dtype::of<float>())) {
      throw Error(fmt::format("cloud: dtype {}, expected float32 (metres, camera frame)",
                              py::str(a.dtype()).cast<std::string>()));
    }
    m.kind = Measurement::Kind::kCloud;
    m.data = a.data();
    return m;
  }
  const py::array a = checkedArray(depth, "depth", 2, camera);
  if (a.dtype().is(py::dtype::of<std::uint16_t>())) {
    if (!(depth_scale_m > 0) || !std::isfinite(depth_scale_m)) {
      throw Error(fmt::format("depth_scale: must be positive (metres per unit), got {}", depth_scale_m));
    }
    m.kind = Measurement::Kind::kDepth16;
  } else if (a.dtype().is(py::dtype::of<float>())) {
    m.kind = Measurement::Kind::kDepthFloat;
  } else {
    throw Error(fmt::format("depth: dtype {}, expected uint16 (units of depth_scale) or float32 (metres)",
                            py::str(a.dtype()).cast<std::string>()));
  }
  m.data = a.data();
  return m;
}

recon::OrganizedCloud Measurement::cloud(const sensor::PinholeCamera& camera) const {
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  switch (kind) {
    case Kind::kDepth16:
      return recon::cloudFromDepth(std::span(static_cast<const std::uint16_t*>(data), n), width, height, camera,
                                   depth_scale_m);
    case Kind::kDepthFloat:
      return recon::cloudFromDepth(std::span(static_cast<const float*>(data), n), width, height, camera);
    case Kind::kCloud:
      break;
  }
  recon::OrganizedCloud c;
  c.width = width;
  c.height = height;
  c.intrinsics = camera;
  c.points.resize(n);
  std::memcpy(static_cast<void*>(c.points.data()), data, n * 3 * sizeof(float));
  return c;
}

std::string pathFrom(py::handle value, const std::string& what) {
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  if (py::hasattr(value, "__fspath__")) return value.attr("__fspath__")().cast<std::string>();
  throw Error(fmt::format("{}: expected a path (str or os.PathLike)", what));
}

}  // namespace facet::python
