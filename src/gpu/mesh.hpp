#pragma once
// Internal: the triangles both projectors draw, and the per-pixel limit rules they share.
#include <cmath>
#include <cstdint>
#include <vector>

#include "facet/brep/brep.hpp"
#include "facet/gpu/projection.hpp"

namespace facet::gpu::internal {

// Near clipping plane of both rasterisers (metres); surfaces nearer than this are not drawn.
inline constexpr double kNear_m = 0.01;
inline constexpr double kFar_m = 100.0;

struct ProjectionMesh {
  std::vector<float> positions;         // xyz per vertex, world frame
  std::vector<std::uint32_t> vertex_face;  // face index per vertex (vertices are not shared across faces)
  std::vector<std::uint32_t> indices;   // 3 per triangle
  std::size_t degenerate_faces = 0;
};

/// Triangulates every face; faces the tessellator refuses are skipped and counted.
ProjectionMesh buildMesh(const brep::BRep& brep);
/// Validates camera, limits and pose (throws facet::Error naming the argument).
void checkArguments(const sensor::StereoCamera& camera, const Eigen::Isometry3d& T_world_cam,
                    const sensor::SensorLimits& limits);

/// Depth tolerance of the stereo check at depth z.
inline float stereoTol(float tol_at_1m, float z) { return tol_at_1m * std::max(1.0f, z * z); }

}  // namespace facet::gpu::internal
