#include "gpu/mesh.hpp"

#include "facet/brep/geometry.hpp"
#include "facet/core/error.hpp"

namespace facet::gpu::internal {

ProjectionMesh buildMesh(const brep::BRep& brep) {
  ProjectionMesh mesh;
  for (std::size_t f = 0; f < brep.faces().size(); ++f) {
    brep::Triangulation t;
    brep::FacePolygon fp;
    try {
      fp = brep::facePolygon(brep, static_cast<brep::Index>(f));
      t = brep::triangulate(fp.polygon);
    } catch (const Error&) {
      ++mesh.degenerate_faces;
      continue;
    }
    if (t.triangles.empty()) {
      ++mesh.degenerate_faces;
      continue;
    }
    const auto base = static_cast<std::uint32_t>(mesh.vertex_face.size());
    for (const auto& q : t.points) {
      const Eigen::Vector3d p = fp.frame.toWorld(q);
      mesh.positions.insert(mesh.positions.end(),
                            {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
      mesh.vertex_face.push_back(static_cast<std::uint32_t>(f));
    }
    for (const auto& tri : t.triangles) {
      for (std::uint32_t i : tri) mesh.indices.push_back(base + i);
    }
  }
  return mesh;
}

void checkArguments(const sensor::StereoCamera& camera, const Eigen::Isometry3d& T_world_cam,
                    const sensor::SensorLimits& limits) {
  camera.check();
  limits.check();
  sensor::checkRigid(T_world_cam, "T_world_cam");
}

}  // namespace facet::gpu::internal
