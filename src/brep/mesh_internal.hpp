#pragma once
// Internal to src/brep: the steps of the mesh import (facet/brep/mesh_import.hpp) after welding, on one
// indexed triangle mesh in metres: the surface checks (mesh_topology.cpp) and the faces
// (mesh_faces.cpp).
#include <array>
#include <cstddef>
#include <vector>

#include "facet/brep/mesh_import.hpp"

namespace facet::brep::detail {

using Triangle = std::array<Index, 3>;

/// Triangles below this area are degenerate: their normal means nothing.
inline constexpr double kMinTriangleArea_m2 = 1e-12;

struct TriMesh {
  std::vector<Eigen::Vector3d> positions;  // welded, metres
  std::vector<Triangle> triangles;
  std::vector<Index> source;  // per triangle: the caller's triangle it came from, for messages
};

/// Per triangle, the triangle across edge k (from corner k to corner k + 1).
using Adjacency = std::vector<std::array<Index, 3>>;

/// Checks that the triangles bound one solid (every edge shared by exactly two, one connected part,
/// orientable, a volume) and flips them so that they agree and face outward. Returns the adjacency of
/// the oriented mesh; `flipped` counts the triangles turned over. Throws facet::Error (kInvalidModel).
Adjacency orientClosedSurface(TriMesh& mesh, std::size_t& flipped);

/// Throws facet::Error (kInvalidModel) naming two triangles (by `source`) without a common vertex that
/// cross each other by more than `tol_m`.
void checkNoSelfIntersection(const TriMesh& mesh, double tol_m);

/// The planar faces of an oriented closed mesh as a valid, closed B-Rep; fills stats.faces and .holes.
BRep facesToBRep(const TriMesh& mesh, const Adjacency& adjacency, const MeshImportParams& params,
                 MeshImportStats& stats);

}  // namespace facet::brep::detail
