#pragma once
/// @file
/// A closed triangle (or polygon) mesh, from CAD (STL, OBJ, PLY) or a scan, turned into a B-Rep for the
/// object database: coplanar neighbouring triangles merged into planar faces with holes, curved patches
/// kept as facets (one face per triangle, or per coplanar group). Metres in the result.
///
/// The mesh must bound one solid: closed (every edge shared by exactly two triangles), manifold, one
/// part, with a volume, not intersecting itself. Triangles are reoriented to agree with their
/// neighbours and to face outward, so the file's winding does not matter. Every call that refuses a
/// mesh throws facet::Error naming the problem (with an example edge or the two triangles).

#include <facet/brep/brep.hpp>

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <filesystem>
#include <numbers>
#include <vector>

namespace facet::brep {

/// How the triangles are read and merged. Tolerances are in metres, after `scale`.
struct MeshImportParams {
  /// Metres per mesh unit (0.001 for a file in millimetres, 0.01 for centimetres). Must be > 0.
  double scale = 1.0;
  /// A triangle joins a face when its normal is within this angle of the face's normal (the normal of
  /// the triangle the face grew from). In [0, π/2); 0.5° by default.
  double angle_tol_rad = 0.5 * std::numbers::pi / 180.0;
  /// ... and when each of its vertices lies within this distance of that triangle's plane: a vertex this
  /// far off breaks the merge. Also how far a vertex on the seam of two faces may lie off the line of its
  /// neighbours and still be dropped. In [0, 0.001] m; 0.1 mm by default.
  double distance_tol_m = 1e-4;
  /// Vertices closer than this are welded into one (STL and per-face PLY repeat every vertex per
  /// triangle). Also the height under which a triangle counts as a sliver, and the contact the
  /// self-intersection check allows. In [0, 0.001] m; 1 µm by default.
  double weld_tol_m = 1e-6;
};

/// What an import found, for a report ("1,204 triangles → 6 planar faces").
struct MeshImportStats {
  std::size_t polygons = 0;         ///< polygons in the file (importMesh only; 0 from memory)
  std::size_t vertices = 0;         ///< vertices given
  std::size_t triangles = 0;        ///< triangles given (polygons of more than 3 vertices triangulated)
  std::size_t welded_vertices = 0;  ///< distinct vertices after welding
  /// Dropped: a vertex repeated after welding, a sliver (its neighbour split instead) or no area; from a
  /// file also the polygons of fewer than 3 distinct vertices.
  std::size_t degenerate_triangles = 0;
  std::size_t reoriented_triangles = 0;  ///< flipped to agree with their neighbours and face outward
  std::size_t faces = 0;                 ///< faces of the B-Rep
  std::size_t holes = 0;                 ///< hole loops over all faces
};

/// Reads a mesh file (.stl ASCII or binary, .obj, .ply; the extension in any case decides) through
/// PCL's VTK readers and converts it with meshToBRep. Polygons of more than three vertices are
/// triangulated in their own plane. `stats`, when given, is filled on success.
/// Throws facet::Error:
/// - ErrorCode::kInvalidArgument: another extension (the message names it and the three supported
///   ones), or invalid `params` (the field named);
/// - ErrorCode::kInvalidFile, prefixed with the path: a missing or unreadable file, one without
///   triangles ("no triangles"), a vertex with a NaN or infinite coordinate (where().element: its
///   index), a polygon that crosses itself;
/// - ErrorCode::kInvalidModel (or the builder's codes), prefixed with the path: the mesh is no solid's
///   surface (meshToBRep says how).
BRep importMesh(const std::filesystem::path& path, const MeshImportParams& params = {},
                MeshImportStats* stats = nullptr);

/// The conversion itself, from memory: `vertices` in mesh units (multiplied by `params.scale`; with the
/// default 1, metres), `triangles` as indices into them (any winding). The steps: weld vertices
/// closer than weld_tol_m; drop degenerate triangles (a sliver, three distinct vertices but no area or
/// a height under weld_tol_m, splits its neighbour instead, so that it leaves no crack; what has no
/// area, under 1e-12 m², after that is dropped); check that every edge has exactly two
/// triangles; orient them consistently and outward (by the enclosed volume); check for
/// self-intersection (two triangles without a common vertex that cross); grow planar faces over
/// neighbouring triangles; chain each face's border into loops (the largest the outer one, the others
/// holes), dropping the vertices only two faces meet at (they lie on the straight seam between them);
/// fit each face's plane (least squares over its vertices, oriented outward); build with
/// BRep::buildIndexed, face IDs 1..n in order of decreasing area (ties: the order the faces grew in,
/// from the largest triangle down), and check validate() and that every half-edge has a twin.
/// Throws facet::Error:
/// - ErrorCode::kInvalidArgument: invalid `params`, a triangle's vertex index out of range, or a vertex
///   that is not finite or beyond ±10 km after scaling (where().element: the vertex);
/// - ErrorCode::kInvalidModel: no triangles, "the mesh is not closed: N edges belong to one triangle
///   only, e.g. the edge from (x, y, z) to (x, y, z)", "the mesh is not manifold: ...", not orientable,
///   "the mesh has K separate parts; import one solid per file", no enclosed volume, "the mesh
///   intersects itself: triangles i and j" (indices into `triangles`), or merged faces that fail the
///   B-Rep's checks;
/// - the builder's codes (kInvalidFace, kInvalidHole with where().face) for a merged face it refuses.
BRep meshToBRep(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<Index, 3>>& triangles,
                const MeshImportParams& params = {}, MeshImportStats* stats = nullptr);

}  // namespace facet::brep
