// ROS messages' contents into facet's types, without ROS: see messages.hpp.
#include "messages.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include "facet/brep/geometry.hpp"
#include "facet/core/error.hpp"

namespace facet::rosio {
namespace {

template <typename T>
T readValue(const std::uint8_t* p, bool big_endian) {
  std::array<std::uint8_t, sizeof(T)> bytes;
  std::memcpy(bytes.data(), p, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big)) std::reverse(bytes.begin(), bytes.end());
  T v;
  std::memcpy(&v, bytes.data(), sizeof(T));
  return v;
}

// The image's rows as a dense vector of T (width × height), after checking its sizes.
template <typename T>
std::vector<T> denseRows(const plain::Image& image) {
  const std::size_t row = static_cast<std::size_t>(image.width) * sizeof(T);
  if (image.step < row) {
    throw Error(fmt::format("{} image: step {} bytes is shorter than a row of {} pixels ({} bytes)", image.encoding,
                            image.step, image.width, row));
  }
  if (image.data.size() < static_cast<std::size_t>(image.step) * image.height) {
    throw Error(fmt::format("{} image {} x {}: {} bytes of data, expected height x step = {}", image.encoding,
                            image.width, image.height, image.data.size(),
                            static_cast<std::size_t>(image.step) * image.height));
  }
  std::vector<T> out(static_cast<std::size_t>(image.width) * image.height);
  for (std::uint32_t v = 0; v < image.height; ++v) {
    const std::uint8_t* src = image.data.data() + static_cast<std::size_t>(v) * image.step;
    for (std::uint32_t u = 0; u < image.width; ++u) {
      out[static_cast<std::size_t>(v) * image.width + u] = readValue<T>(src + u * sizeof(T), image.big_endian);
    }
  }
  return out;
}

}  // namespace

recon::OrganizedCloud cloudFromImage(const plain::Image& image, const sensor::PinholeCamera& camera,
                                     double depth_scale_m) {
  if (static_cast<int>(image.width) != camera.width || static_cast<int>(image.height) != camera.height) {
    throw Error(fmt::format("the depth image is {} x {}, the camera (camera info) {} x {}", image.width, image.height,
                            camera.width, camera.height));
  }
  const int w = static_cast<int>(image.width), h = static_cast<int>(image.height);
  if (image.encoding == "16UC1" || image.encoding == "mono16") {
    return recon::cloudFromDepth(denseRows<std::uint16_t>(image), w, h, camera, depth_scale_m);
  }
  checkDepthEncoding(image.encoding);
  return recon::cloudFromDepth(denseRows<float>(image), w, h, camera);
}

void checkDepthEncoding(const std::string& encoding) {
  if (encoding == "16UC1" || encoding == "mono16" || encoding == "32FC1") return;
  throw Error(
      fmt::format("encoding '{}' is not a depth encoding facet reads (16UC1 or mono16: units of the depth "
                  "scale, millimetres by default; 32FC1: metres)",
                  encoding));
}

sensor::PinholeCamera cameraFromInfo(const std::array<double, 9>& K, std::uint32_t width, std::uint32_t height) {
  if (K[1] != 0.0 || K[3] != 0.0 || K[6] != 0.0 || K[7] != 0.0 || K[8] != 1.0) {
    throw Error(
        fmt::format("camera info: K = [{}] is not a pinhole matrix [fx 0 cx, 0 fy cy, 0 0 1]", fmt::join(K, ", ")));
  }
  sensor::PinholeCamera camera{.width = static_cast<int>(width),
                               .height = static_cast<int>(height),
                               .fx = K[0],
                               .fy = K[4],
                               .cx = K[2],
                               .cy = K[5]};
  camera.check();
  return camera;
}

recon::OrganizedCloud cloudFromPointCloud(const plain::Cloud& cloud) {
  if (cloud.height <= 1) {
    throw Error(fmt::format("point cloud {} x {}: not organized (height 1); facet needs the camera's pixel grid",
                            cloud.width, cloud.height));
  }
  if (cloud.x_offset < 0 || cloud.y_offset < 0 || cloud.z_offset < 0) {
    throw Error("point cloud: needs FLOAT32 fields x, y and z");
  }
  const auto need = static_cast<std::size_t>(std::max({cloud.x_offset, cloud.y_offset, cloud.z_offset})) + 4;
  if (cloud.point_step < need || cloud.row_step < static_cast<std::size_t>(cloud.point_step) * cloud.width ||
      cloud.data.size() < static_cast<std::size_t>(cloud.row_step) * cloud.height) {
    throw Error(fmt::format("point cloud {} x {}: {} bytes of data do not hold its rows (point_step {}, row_step {})",
                            cloud.width, cloud.height, cloud.data.size(), cloud.point_step, cloud.row_step));
  }
  recon::OrganizedCloud out;
  out.width = static_cast<int>(cloud.width);
  out.height = static_cast<int>(cloud.height);
  out.points.resize(static_cast<std::size_t>(cloud.width) * cloud.height);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::uint32_t v = 0; v < cloud.height; ++v) {
    for (std::uint32_t u = 0; u < cloud.width; ++u) {
      const std::uint8_t* p = cloud.data.data() + static_cast<std::size_t>(v) * cloud.row_step +
                              static_cast<std::size_t>(u) * cloud.point_step;
      Eigen::Vector3f q(readValue<float>(p + cloud.x_offset, cloud.big_endian),
                        readValue<float>(p + cloud.y_offset, cloud.big_endian),
                        readValue<float>(p + cloud.z_offset, cloud.big_endian));
      if (!q.allFinite() || q.z() <= 0.0f) q.setConstant(nan);
      out.points[static_cast<std::size_t>(v) * cloud.width + u] = q;
    }
  }
  return out;
}

Eigen::Isometry3d isometryFromMatrix(const plain::Matrix4& m) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = m[static_cast<std::size_t>(4 * r + c)];
  }
  return T;
}

std::vector<plain::FaceMarker> faceMarkers(const brep::BRep& world, const ViewReport& last_view) {
  const auto in = [](const std::vector<brep::FaceId>& set, brep::FaceId f) {
    return std::find(set.begin(), set.end(), f) != set.end();
  };
  const brep::TriangleMesh mesh = brep::triangulate(world);
  std::vector<plain::FaceMarker> markers(world.faces().size());
  for (std::size_t i = 0; i < world.faces().size(); ++i) {
    const brep::Face& f = world.faces()[i];
    plain::FaceMarker& m = markers[i];
    m.face = f.id;
    if (f.working_surface) {
      m.rgba = {0.85f, 0.80f, 0.70f, 1.0f};
    } else if (in(last_view.changes.validated, f.id)) {
      m.rgba = {0.20f, 0.75f, 0.30f, 1.0f};
    } else if (in(last_view.update.inserted, f.id)) {
      m.rgba = {0.20f, 0.45f, 0.90f, 1.0f};
    } else if (in(last_view.changes.occluded, f.id)) {
      m.rgba = {0.45f, 0.45f, 0.45f, 1.0f};
    }
  }
  for (std::size_t t = 0; t < mesh.triangle_face.size(); ++t) {
    plain::FaceMarker& m = markers[static_cast<std::size_t>(mesh.triangle_face[t])];
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3f& p = mesh.positions[mesh.indices[3 * t + static_cast<std::size_t>(k)]];
      m.triangle_points.push_back({p.x(), p.y(), p.z()});
    }
  }
  return markers;
}

}  // namespace facet::rosio
