#include "gpu/mesh.hpp"

#include "facet/brep/geometry.hpp"

#include "facet/core/error.hpp"

#include <Eigen/Geometry>

namespace facet::gpu::internal {

ProjectionMesh buildMesh(const brep::BRep& brep) {
  ProjectionMesh mesh;
  MeshScratch scratch;
  buildMesh(brep, mesh, scratch);
  return mesh;
}

void buildMesh(const brep::BRep& brep, ProjectionMesh& mesh, MeshScratch& scratch) {
  mesh.positions.clear();
  mesh.vertex_face.clear();
  mesh.indices.clear();
  mesh.degenerate_faces = 0;
  mesh.faces.clear();
  for (std::uint32_t f = 0; f < brep.faces().size(); ++f) {
    brep::FacePolygon& fp = scratch.polygon;
    brep::Triangulation& t = scratch.triangles;
    try {
      brep::facePolygon(brep, static_cast<brep::Index>(f), fp);
      brep::triangulate(fp.polygon, t);
    } catch (const Error&) {
      ++mesh.degenerate_faces;
      continue;
    }
    if (t.triangles.empty()) {
      ++mesh.degenerate_faces;
      continue;
    }
    const auto base = static_cast<std::uint32_t>(mesh.vertex_face.size());
    Eigen::AlignedBox3d box;
    for (const auto& q : t.points) {
      const Eigen::Vector3d p = fp.frame.toWorld(q);
      box.extend(p);
      mesh.positions.insert(mesh.positions.end(),
                            {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
      mesh.vertex_face.push_back(f);
    }
    ProjectionMesh::FaceRange range;
    range.first = static_cast<std::uint32_t>(mesh.indices.size());
    for (const auto& tri : t.triangles) {
      for (std::uint32_t i : tri) mesh.indices.push_back(base + i);
    }
    range.count = static_cast<std::uint32_t>(mesh.indices.size()) - range.first;
    range.center = box.center().cast<float>();
    range.radius = static_cast<float>(0.5 * box.diagonal().norm()) * 1.0001f + 1e-6f;
    mesh.faces.push_back(range);
  }
}

void checkArguments(const sensor::StereoCamera& camera, const Eigen::Isometry3d& T_world_cam,
                    const sensor::SensorLimits& limits) {
  camera.check();
  limits.check();
  sensor::checkRigid(T_world_cam, "T_world_cam");
}

}  // namespace facet::gpu::internal
