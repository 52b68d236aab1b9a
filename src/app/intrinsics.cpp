// The intrinsics file of `facet classify`, `update`, `track` and `recognize` (K as three lines of three
// numbers), and the sensor those commands project with.
#include <fmt/format.h>

#include <cstdio>
#include <fstream>

#include "app/commands.hpp"
#include "facet/core/error.hpp"

namespace facet::app {

sensor::PinholeCamera readIntrinsics(const std::string& path, const std::string& size) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("{}: cannot open intrinsics file", path), ErrorCode::kInvalidFile);
  Eigen::Matrix3d K;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      if (!(in >> K(r, c))) {
        throw Error(fmt::format("{}: expected a 3 x 3 matrix K (fx 0 cx / 0 fy cy / 0 0 1)", path),
                    ErrorCode::kInvalidFile);
      }
    }
  }
  int w = 0, h = 0;
  if (std::sscanf(size.c_str(), "%dx%d", &w, &h) != 2)
    throw Error(fmt::format("--size '{}': expected WxH, e.g. 752x480", size));
  sensor::PinholeCamera cam{.width = w, .height = h, .fx = K(0, 0), .fy = K(1, 1), .cx = K(0, 2), .cy = K(1, 2)};
  cam.check();
  return cam;
}

sensor::SensorConfig sensorFromOptions(const std::string& sensor_file, const std::string& intrinsics,
                                       const std::string& size, const char* who) {
  sensor::SensorConfig config =
      sensor_file.empty() ? sensor::nominalEnsensoN10() : sensor::loadSensorConfig(sensor_file);
  if (!intrinsics.empty()) {
    if (size.empty()) throw Error(fmt::format("{}: --intrinsics needs --size WxH", who));
    config.camera = sensor::StereoCamera::rectified(readIntrinsics(intrinsics, size), config.camera.baseline_m());
  }
  return config;
}

}  // namespace facet::app
