// CPU reference of φ: the same triangles, pixel centres, culling and limits as the Vulkan shaders.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "facet/gpu/projection.hpp"
#include "gpu/mesh.hpp"

namespace facet::gpu {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

using Target = internal::ReferenceRasteriser::Target;

// Draws the mesh seen from T_cam_world into target (z-buffer, back faces culled).
void rasterise(const internal::ProjectionMesh& mesh, const sensor::PinholeCamera& cam,
               const Eigen::Isometry3f& T_cam_world, Target& target) {
  target.face.assign(static_cast<std::size_t>(target.width) * static_cast<std::size_t>(target.height), UINT32_MAX);
  target.depth.assign(target.face.size(), kInf);
  const auto fx = static_cast<float>(cam.fx), fy = static_cast<float>(cam.fy);
  const auto cx = static_cast<float>(cam.cx), cy = static_cast<float>(cam.cy);
  const auto near = static_cast<float>(internal::kNear_m);
  std::array<Eigen::Vector3f, 4> poly;
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    std::array<Eigen::Vector3f, 3> p;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = mesh.indices[t + static_cast<std::size_t>(k)];
      p[static_cast<std::size_t>(k)] =
          T_cam_world * Eigen::Vector3f(mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]);
    }
    // Front-facing: the triangle's normal points towards the camera centre.
    if ((p[1] - p[0]).cross(p[2] - p[0]).dot(p[0]) >= 0) continue;
    // Clip against the near plane (at most one extra vertex for a triangle).
    std::size_t n = 0;
    for (std::size_t k = 0; k < 3; ++k) {
      const Eigen::Vector3f& a = p[k];
      const Eigen::Vector3f& b = p[(k + 1) % 3];
      if (a.z() >= near) poly[n++] = a;
      if ((a.z() >= near) != (b.z() >= near)) poly[n++] = a + (b - a) * ((near - a.z()) / (b.z() - a.z()));
    }
    if (n < 3) continue;
    const std::uint32_t face = mesh.vertex_face[mesh.indices[t]];
    for (std::size_t k = 1; k + 1 < n; ++k) {
      const std::array<Eigen::Vector3f, 3> q{poly[0], poly[k], poly[k + 1]};
      std::array<Eigen::Vector2f, 3> s;  // framebuffer coordinates: pixel (i, j) has its centre at (i + .5, j + .5)
      for (std::size_t m = 0; m < 3; ++m) {
        s[m] = {fx * q[m].x() / q[m].z() + cx + 0.5f, fy * q[m].y() / q[m].z() + cy + 0.5f};
      }
      const float area = (s[1] - s[0]).x() * (s[2] - s[0]).y() - (s[1] - s[0]).y() * (s[2] - s[0]).x();
      if (area == 0) continue;
      const int i0 = std::max(0, static_cast<int>(std::ceil(std::min({s[0].x(), s[1].x(), s[2].x()}) - 0.5f)));
      const int i1 =
          std::min(target.width - 1, static_cast<int>(std::floor(std::max({s[0].x(), s[1].x(), s[2].x()}) - 0.5f)));
      const int j0 = std::max(0, static_cast<int>(std::ceil(std::min({s[0].y(), s[1].y(), s[2].y()}) - 0.5f)));
      const int j1 =
          std::min(target.height - 1, static_cast<int>(std::floor(std::max({s[0].y(), s[1].y(), s[2].y()}) - 0.5f)));
      const float inv_area = 1.0f / area;
      const Eigen::Vector3f inv_z(1.0f / q[0].z(), 1.0f / q[1].z(), 1.0f / q[2].z());
      for (int j = j0; j <= j1; ++j) {
        for (int i = i0; i <= i1; ++i) {
          const Eigen::Vector2f c(static_cast<float>(i) + 0.5f, static_cast<float>(j) + 0.5f);
          auto edge = [&](const Eigen::Vector2f& a, const Eigen::Vector2f& b) {
            return ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x()) * inv_area;
          };
          const float w0 = edge(s[1], s[2]), w1 = edge(s[2], s[0]), w2 = edge(s[0], s[1]);
          if (w0 < 0 || w1 < 0 || w2 < 0) continue;
          const float z = 1.0f / (w0 * inv_z[0] + w1 * inv_z[1] + w2 * inv_z[2]);
          const std::size_t k2 =
              static_cast<std::size_t>(j) * static_cast<std::size_t>(target.width) + static_cast<std::size_t>(i);
          if (z < target.depth[k2]) {
            target.depth[k2] = z;
            target.face[k2] = face;
          }
        }
      }
    }
  }
}

}  // namespace

scene::Projection projectReference(const brep::BRep& brep, const sensor::StereoCamera& camera,
                                   const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits) {
  internal::checkArguments(camera, T_world_cam, limits);
  scene::Projection out;
  internal::ReferenceRasteriser().project(internal::buildMesh(brep), brep, camera, T_world_cam, limits, out);
  return out;
}

namespace internal {

void ReferenceRasteriser::project(const ProjectionMesh& mesh, const brep::BRep& brep,
                                  const sensor::StereoCamera& camera, const Eigen::Isometry3d& T_world_cam,
                                  const sensor::SensorLimits& limits, scene::Projection& out) {
  const sensor::PinholeCamera& cam = camera.left;
  left_.width = right_.width = cam.width;
  left_.height = right_.height = cam.height;
  const Eigen::Isometry3f T_cam_world = T_world_cam.inverse().cast<float>();
  rasterise(mesh, cam, T_cam_world, left_);
  if (limits.stereo_check) {
    rasterise(mesh, cam, (camera.T_left_right.inverse() * T_world_cam.inverse()).cast<float>(), right_);
  }
  const Target& left = left_;
  const Target& right = right_;

  out.width = cam.width;
  out.height = cam.height;
  out.degenerate_faces = mesh.degenerate_faces;
  const std::size_t n = left.face.size();
  out.face_id.assign(n, brep::kNoFace);
  out.depth_m.assign(left.depth.begin(), left.depth.end());
  out.flags.assign(n, 0);
  out.face_pixels.assign(brep.faces().size(), 0);
  std::vector<Eigen::Vector3f>& normals_cam = normals_cam_;
  normals_cam.resize(brep.faces().size());
  for (std::size_t f = 0; f < brep.faces().size(); ++f) {
    normals_cam[f] = T_cam_world.linear() * brep.faces()[f].plane.normal.cast<float>();
  }
  const auto fx = static_cast<float>(cam.fx), fy = static_cast<float>(cam.fy);
  const auto cx = static_cast<float>(cam.cx), cy = static_cast<float>(cam.cy);
  const auto cos_max = static_cast<float>(std::cos(limits.incidence_max_rad));
  const auto baseline = static_cast<float>(camera.baseline_m());
  for (int j = 0; j < cam.height; ++j) {
    for (int i = 0; i < cam.width; ++i) {
      const std::size_t k = out.index(i, j);
      const std::uint32_t f = left.face[k];
      if (f == UINT32_MAX) continue;
      out.face_id[k] = brep.faces()[f].id;
      const float z = left.depth[k];
      const Eigen::Vector3f p((static_cast<float>(i) - cx) / fx * z, (static_cast<float>(j) - cy) / fy * z, z);
      std::uint8_t flags = 0;
      if (z < static_cast<float>(limits.range_min_m) || z > static_cast<float>(limits.range_max_m))
        flags |= scene::kOutOfRange;
      if (-normals_cam[f].dot(p.normalized()) < cos_max) flags |= scene::kGrazing;
      if (limits.stereo_check) {
        const float ur = fx * (p.x() - baseline) / z + cx;
        const int ir = static_cast<int>(std::floor(ur + 0.5f));
        const bool seen = ir >= 0 && ir < cam.width &&
                          right.depth[out.index(ir, j)] >=
                              z - internal::stereoTol(static_cast<float>(limits.stereo_depth_tol_m), z) &&
                          right.depth[out.index(ir, j)] < kInf;
        if (!seen) flags |= scene::kStereoShadow;
      }
      if (flags == 0) {
        flags = scene::kMeasurable;
        ++out.face_pixels[f];
      }
      out.flags[k] = flags;
    }
  }
  for (std::size_t k = 0; k < n; ++k) {
    if ((out.flags[k] & scene::kMeasurable) &&
        out.face_pixels[left.face[k]] < static_cast<std::uint32_t>(limits.min_face_pixels)) {
      out.flags[k] = scene::kTooSmall;
    }
  }
}

}  // namespace internal
}  // namespace facet::gpu
