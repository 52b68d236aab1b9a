#pragma once
// Internal: the triangles both projectors draw, and the per-pixel limit rules they share.
#include <cmath>
#include <cstdint>
#include <vector>

#include "facet/brep/brep.hpp"
#include "facet/brep/geometry.hpp"
#include "facet/gpu/projection.hpp"

namespace facet::gpu::internal {

// Near clipping plane of both rasterisers (metres); surfaces nearer than this are not drawn.
inline constexpr double kNear_m = 0.01;
inline constexpr double kFar_m = 100.0;

struct ProjectionMesh {
  std::vector<float> positions;            // xyz per vertex, world frame
  std::vector<std::uint32_t> vertex_face;  // face index per vertex (vertices are not shared across faces)
  std::vector<std::uint32_t> indices;      // 3 per triangle, face after face
  std::size_t degenerate_faces = 0;
  /// Per drawn face: its run of `indices` and a sphere around its points (world frame), for culling.
  struct FaceRange {
    std::uint32_t first = 0, count = 0;
    Eigen::Vector3f center = Eigen::Vector3f::Zero();
    float radius = 0.0f;
  };
  std::vector<FaceRange> faces;
};

/// What buildMesh needs per face, kept by callers that triangulate model after model.
struct MeshScratch {
  brep::FacePolygon polygon;
  brep::Triangulation triangles;
};

/// Triangulates every face into `mesh` (its buffers reused); faces the tessellator refuses are
/// skipped and counted. (Drawing faces by increasing area, so that early depth tests spare the
/// table behind the objects, was tried: no gain on lavapipe, and ties at equal depth then fall
/// differently.)
void buildMesh(const brep::BRep& brep, ProjectionMesh& mesh, MeshScratch& scratch);
ProjectionMesh buildMesh(const brep::BRep& brep);
/// Validates camera, limits and pose (throws facet::Error naming the argument).
void checkArguments(const sensor::StereoCamera& camera, const Eigen::Isometry3d& T_world_cam,
                    const sensor::SensorLimits& limits);

/// The CPU reference rasteriser of φ over an already triangulated model, into buffers it and the
/// caller keep from call to call (projectReference builds the mesh and calls it once; the CPU
/// backend and the benchmarks keep a model's mesh while the model stays the same).
class ReferenceRasteriser {
 public:
  void project(const ProjectionMesh& mesh, const brep::BRep& brep, const sensor::StereoCamera& camera,
               const Eigen::Isometry3d& T_world_cam, const sensor::SensorLimits& limits, scene::Projection& out);

  struct Target {
    int width = 0, height = 0;
    std::vector<std::uint32_t> face;  // face index, or UINT32_MAX
    std::vector<float> depth;
  };

 private:
  Target left_, right_;
  std::vector<Eigen::Vector3f> normals_cam_;
};

/// Depth tolerance of the stereo check at depth z.
inline float stereoTol(float tol_at_1m, float z) { return tol_at_1m * std::max(1.0f, z * z); }

}  // namespace facet::gpu::internal
