#pragma once
// Python and NumPy values into facet's types and back, for the bindings (python/*.cpp). Not API.
// Every check names the argument it refuses and throws facet::Error (kInvalidArgument), which
// reaches Python as facet.Error.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "facet/recon/cloud.hpp"
#include "facet/sensor/camera.hpp"

namespace facet::python {

namespace py = pybind11;

/// A dict, list, str, int, float, bool or None (nested) as JSON; anything else is refused, naming `what`.
nlohmann::json toJson(py::handle value, const std::string& what);
/// JSON as the same Python values (dict, list, str, int, float, bool, None).
py::object fromJson(const nlohmann::json& value);

/// A 4 × 4 rigid transform (any real dtype): finite, then sensor::checkRigid.
Eigen::Isometry3d poseFromArray(py::handle array, const std::string& what);
py::array_t<double> poseToArray(const Eigen::Isometry3d& T);
py::array_t<double> vectorToArray(const Eigen::VectorXd& v);
py::array_t<double> pointsToArray(const std::vector<Eigen::Vector3d>& points);  ///< N × 3

/// A view's measurement as the C++ call reads it, checked with the GIL held: the NumPy array's
/// buffer (kept alive by the caller's reference), so the conversion into a cloud runs after the GIL
/// is released. Exactly one of depth (H × W uint16 in depth_scale_m units, or float32 metres) and
/// cloud (H × W × 3 float32, camera frame, NaN where nothing was measured) must be given; it must be
/// C-contiguous and of the camera's size.
struct Measurement {
  const void* data = nullptr;
  enum class Kind { kDepth16, kDepthFloat, kCloud } kind = Kind::kDepth16;
  int width = 0, height = 0;
  double depth_scale_m = 0.001;
  /// The organized cloud in the camera frame (call without the GIL).
  recon::OrganizedCloud cloud(const sensor::PinholeCamera& camera) const;
};
Measurement measurementFromArrays(const py::object& depth, const py::object& cloud, const sensor::PinholeCamera& camera,
                                  double depth_scale_m);

/// A path argument: str or os.PathLike.
std::string pathFrom(py::handle value, const std::string& what);

}  // namespace facet::python
