// Mesh files to B-Reps: reading STL, OBJ and PLY through PCL's VTK readers, polygons to triangles,
// scaling, welding and degenerate triangles; the surface checks are in mesh_topology.cpp, the faces in
// mesh_faces.cpp.
#include "facet/brep/mesh_import.hpp"

#include <fmt/format.h>
#include <pcl/PolygonMesh.h>
#include <pcl/conversions.h>
#include <pcl/io/vtk_lib_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <vtkObject.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <string>
#include <system_error>
#include <unordered_map>

#include "brep/mesh_internal.hpp"
#include "core/file_error.hpp"
#include "facet/brep/geometry.hpp"
#include "facet/core/error.hpp"

namespace facet::brep {
namespace {

using detail::Triangle;
using detail::TriMesh;

// The builder's bound on coordinates: beyond ±10 km a model is corrupt.
constexpr double kMaxCoordinate_m = 1e4;

void checkParams(const MeshImportParams& p) {
  auto refuse = [](const char* name, double value, const char* range) {
    throw Error(fmt::format("MeshImportParams: {} = {} is outside {}", name, value, range),
                ErrorCode::kInvalidArgument);
  };
  if (!(std::isfinite(p.scale) && p.scale > 0)) refuse("scale", p.scale, "(0, ∞) (metres per mesh unit)");
  if (!(p.angle_tol_rad >= 0 && p.angle_tol_rad < std::numbers::pi / 2))
    refuse("angle_tol_rad", p.angle_tol_rad, "[0, π/2)");
  // Up to half the builder's planarity tolerance (2 mm), so that a face's fitted plane keeps its vertices.
  if (!(p.distance_tol_m >= 0 && p.distance_tol_m <= 0.001)) refuse("distance_tol_m", p.distance_tol_m, "[0, 0.001] m");
  if (!(p.weld_tol_m >= 0 && p.weld_tol_m <= 0.001)) refuse("weld_tol_m", p.weld_tol_m, "[0, 0.001] m");
}

std::vector<Eigen::Vector3d> scaledVertices(const std::vector<Eigen::Vector3d>& vertices, double scale) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(vertices.size());
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    const Eigen::Vector3d p = vertices[i] * scale;
    if (!p.allFinite() || p.cwiseAbs().maxCoeff() > kMaxCoordinate_m) {
      const Eigen::Vector3d& q = vertices[i];
      throw Error(fmt::format("mesh vertex {} ({}, {}, {}) is not finite or lies beyond ±10 km (scale {})", i, q.x(),
                              q.y(), q.z(), scale),
                  ErrorCode::kInvalidArgument, {.element = static_cast<std::int64_t>(i)});
    }
    out.push_back(p);
  }
  return out;
}

void checkIndices(const std::vector<std::array<Index, 3>>& triangles, std::size_t vertex_count) {
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    for (Index v : triangles[t]) {
      if (v < 0 || static_cast<std::size_t>(v) >= vertex_count) {
        throw Error(fmt::format("mesh triangle {}: vertex index {} out of range (the mesh has {} vertices)", t, v,
                                vertex_count),
                    ErrorCode::kInvalidArgument, {.element = static_cast<std::int64_t>(t)});
      }
    }
  }
}

// The cell of a point in a grid of `cell_m` cubes, hashed. Two cells that collide only add candidates,
// which the distance test sorts out.
std::uint64_t cellKey(const Eigen::Vector3d& p, double cell_m, int dx, int dy, int dz) {
  const auto x = static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(p.x() / cell_m)) + dx);
  const auto y = static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(p.y() / cell_m)) + dy);
  const auto z = static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(p.z() / cell_m)) + dz);
  return (x * 0x9E3779B97F4A7C15ull) ^ (y * 0xC2B2AE3D27D4EB4Full) ^ (z * 0x165667B19E3779F9ull);
}

// Vertices closer than tol_m become one, the first of them: a hash grid of tol_m cells, so each vertex
// looks at the 27 cells around its own (O(n), not O(n²)). Returns the welded index of every vertex.
std::vector<Index> weld(const std::vector<Eigen::Vector3d>& points, double tol_m,
                        std::vector<Eigen::Vector3d>& welded) {
  const double cell_m = std::max(tol_m, 1e-9);
  std::unordered_map<std::uint64_t, std::vector<Index>> grid;
  grid.reserve(points.size());
  std::vector<Index> map(points.size(), kInvalid);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d& p = points[i];
    Index found = kInvalid;
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = grid.find(cellKey(p, cell_m, dx, dy, dz));
          if (it == grid.end()) continue;
          for (Index w : it->second) {
            if ((welded[static_cast<std::size_t>(w)] - p).squaredNorm() <= tol_m * tol_m &&
                (found == kInvalid || w < found)) {
              found = w;
            }
          }
        }
      }
    }
    if (found == kInvalid) {
      found = static_cast<Index>(welded.size());
      welded.push_back(p);
      grid[cellKey(p, cell_m, 0, 0, 0)].push_back(found);
    }
    map[i] = found;
  }
  return map;
}

double area(const TriMesh& mesh, const Triangle& t) {
  const Eigen::Vector3d& a = mesh.positions[static_cast<std::size_t>(t[0])];
  return 0.5 * (mesh.positions[static_cast<std::size_t>(t[1])] - a)
                   .cross(mesh.positions[static_cast<std::size_t>(t[2])] - a)
                   .norm();
}

std::uint64_t directedKey(Index a, Index b) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) | static_cast<std::uint32_t>(b);
}

// A sliver: three distinct vertices, but no area, or the vertex opposite the longest edge within
// tol_m of it (tessellators emit them along collinear loop vertices; float32 files keep them a few
// nanometres off the line, with a normal that means nothing).
bool isSliver(const TriMesh& mesh, const Triangle& t, double tol_m) {
  const double a = area(mesh, t);
  if (a < detail::kMinTriangleArea_m2) return true;
  double longest = 0;
  for (int k = 0; k < 3; ++k) {
    longest = std::max(longest, (mesh.positions[static_cast<std::size_t>(t[(k + 1) % 3])] -
                                 mesh.positions[static_cast<std::size_t>(t[k])])
                                    .norm());
  }
  return 2 * a / longest < tol_m;
}

// One pass over the slivers. Dropping one alone would leave a crack: its long edge a→b is shared with a
// neighbour, its short ones with two others. So the neighbour (b, a, d) is split at the middle vertex c
// (it lies over the edge: the angles at a and b are acute) into (b, c, d) and (c, a, d), which take
// over the short edges, and the sliver goes. The edge map follows every split, so a fan of slivers
// along a chain of collinear vertices goes in one pass; a sliver whose neighbour is a sliver too waits
// for the next. Returns the number of slivers dropped.
std::size_t splitSliverNeighbours(TriMesh& mesh, const std::vector<std::size_t>& slivers, double tol_m) {
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> by_edge;  // directed edge → triangles
  auto link = [&](std::size_t t, bool add) {
    const Triangle& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      auto& users = by_edge[directedKey(tri[k], tri[(k + 1) % 3])];
      if (add) {
        users.push_back(t);
      } else {
        std::erase(users, t);
      }
    }
  };
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) link(t, true);
  std::vector<char> sliver(mesh.triangles.size(), 0), gone(mesh.triangles.size(), 0);
  for (std::size_t s : slivers) sliver[s] = 1;
  for (std::size_t s : slivers) {
    const Triangle tri = mesh.triangles[s];
    int k = 0;  // the longest edge, from corner k to k + 1
    double longest = -1;
    for (int e = 0; e < 3; ++e) {
      const double len = (mesh.positions[static_cast<std::size_t>(tri[(e + 1) % 3])] -
                          mesh.positions[static_cast<std::size_t>(tri[e])])
                             .squaredNorm();
      if (len > longest) {
        longest = len;
        k = e;
      }
    }
    const Index a = tri[k], b = tri[(k + 1) % 3], c = tri[(k + 2) % 3];
    const auto it = by_edge.find(directedKey(b, a));
    if (it == by_edge.end() || it->second.size() != 1 || sliver[it->second.front()] != 0) continue;
    const std::size_t o = it->second.front();
    const Triangle other = mesh.triangles[o];
    const int j = other[0] == b ? 0 : other[1] == b ? 1 : 2;  // other runs b→a from corner j
    const Index d = other[(j + 2) % 3];
    if (d == c) continue;  // sliver and neighbour are the same two-sided triangle: nothing to split
    link(s, false);
    link(o, false);
    gone[s] = 1;
    mesh.triangles[o] = {b, c, d};
    mesh.triangles.push_back({c, a, d});
    mesh.source.push_back(mesh.source[o]);
    gone.push_back(0);
    for (std::size_t t : {o, mesh.triangles.size() - 1}) {
      sliver.resize(mesh.triangles.size(), 0);
      sliver[t] = isSliver(mesh, mesh.triangles[t], tol_m) ? 1 : 0;
      link(t, true);
    }
  }
  std::size_t dropped = 0;
  std::size_t w = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (gone[t] != 0) {
      ++dropped;
      continue;
    }
    mesh.triangles[w] = mesh.triangles[t];
    mesh.source[w++] = mesh.source[t];
  }
  mesh.triangles.resize(w);
  mesh.source.resize(w);
  return dropped;
}

// Drops triangles that welding left with a repeated vertex, repairs slivers, and drops what has no
// area after that (the edge check then names any crack it leaves). Returns how many went.
std::size_t dropDegenerate(TriMesh& mesh, double weld_tol_m) {
  const std::size_t before = mesh.triangles.size();
  std::size_t w = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Triangle& tri = mesh.triangles[t];
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) continue;
    mesh.triangles[w] = tri;
    mesh.source[w++] = mesh.source[t];
  }
  mesh.triangles.resize(w);
  mesh.source.resize(w);
  // Every pass drops at least one sliver, or ends the repair.
  std::size_t slivers_dropped = 0;
  for (;;) {
    std::vector<std::size_t> slivers;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      if (isSliver(mesh, mesh.triangles[t], weld_tol_m)) slivers.push_back(t);
    }
    if (slivers.empty()) break;
    const std::size_t split = splitSliverNeighbours(mesh, slivers, weld_tol_m);
    slivers_dropped += split;
    if (split == 0) break;
  }
  w = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (area(mesh, mesh.triangles[t]) < detail::kMinTriangleArea_m2) continue;
    mesh.triangles[w] = mesh.triangles[t];
    mesh.source[w++] = mesh.source[t];
  }
  mesh.triangles.resize(w);
  mesh.source.resize(w);
  // Each repaired sliver added the second half of its neighbour: it counts beside the net loss.
  return before - mesh.triangles.size() + slivers_dropped;
}

}  // namespace

BRep meshToBRep(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<Index, 3>>& triangles,
                const MeshImportParams& params, MeshImportStats* stats_out) {
  checkParams(params);
  checkIndices(triangles, vertices.size());
  if (triangles.empty()) throw Error("the mesh has no triangles", ErrorCode::kInvalidModel);
  MeshImportStats stats;
  stats.vertices = vertices.size();
  stats.triangles = triangles.size();
  TriMesh mesh;
  const std::vector<Index> welded = weld(scaledVertices(vertices, params.scale), params.weld_tol_m, mesh.positions);
  stats.welded_vertices = mesh.positions.size();
  mesh.triangles.reserve(triangles.size());
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    const auto& tri = triangles[t];
    mesh.triangles.push_back({welded[static_cast<std::size_t>(tri[0])], welded[static_cast<std::size_t>(tri[1])],
                              welded[static_cast<std::size_t>(tri[2])]});
    mesh.source.push_back(static_cast<Index>(t));
  }
  stats.degenerate_triangles = dropDegenerate(mesh, params.weld_tol_m);
  if (mesh.triangles.empty()) {
    throw Error(fmt::format("the mesh has no triangles with an area: all {} are degenerate (under {} m²)",
                            triangles.size(), detail::kMinTriangleArea_m2),
                ErrorCode::kInvalidModel);
  }
  const detail::Adjacency adjacency = detail::orientClosedSurface(mesh, stats.reoriented_triangles);
  detail::checkNoSelfIntersection(mesh, std::max(params.weld_tol_m, 1e-9));
  BRep b = detail::facesToBRep(mesh, adjacency, params, stats);
  if (stats_out != nullptr) *stats_out = stats;
  return b;
}

namespace {

std::string lowerExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// VTK's readers report a bad file on stderr; a library prints nothing (the error we throw says what
// went wrong), so their messages are off while one reads. VTK keeps the switch process-wide.
class QuietVtk {
 public:
  QuietVtk() : was_(vtkObject::GetGlobalWarningDisplay()) { vtkObject::GlobalWarningDisplayOff(); }
  ~QuietVtk() { vtkObject::SetGlobalWarningDisplay(was_); }
  QuietVtk(const QuietVtk&) = delete;
  QuietVtk& operator=(const QuietVtk&) = delete;

 private:
  int was_;
};

pcl::PolygonMesh readPolygonMesh(const std::filesystem::path& path, const std::string& ext) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec) || !std::ifstream(path, std::ios::binary)) {
    throw Error("cannot open file (missing, not a file or not readable)", ErrorCode::kInvalidFile);
  }
  pcl::PolygonMesh mesh;
  int points = 0;
  try {
    const QuietVtk quiet;
    // The readers by name: pcl::io::loadPolygonFile would match the extension case-sensitively.
    if (ext == ".stl") {
      points = pcl::io::loadPolygonFileSTL(path.string(), mesh);
    } else if (ext == ".obj") {
      points = pcl::io::loadPolygonFileOBJ(path.string(), mesh);
    } else {
      points = pcl::io::loadPolygonFilePLY(path.string(), mesh);
    }
  } catch (const std::exception& e) {  // PCL's own exceptions; VTK reports through its output window
    throw Error(fmt::format("cannot read the mesh: {}", e.what()), ErrorCode::kInvalidFile);
  }
  if (points <= 0 || mesh.polygons.empty() || mesh.cloud.width * mesh.cloud.height == 0) {
    throw Error(fmt::format("no triangles (an empty file, or not a {} mesh the reader understands)", ext.substr(1)),
                ErrorCode::kInvalidFile);
  }
  return mesh;
}

// A polygon of more than three vertices, triangulated in its own plane by the B-Rep's tessellator
// (a fan would fold a concave polygon). A polygon without an area is left out and counted.
void triangulatePolygon(const std::vector<Eigen::Vector3d>& vertices, const std::vector<Index>& ids,
                        std::size_t polygon, std::vector<std::array<Index, 3>>& out, std::size_t& skipped) {
  std::vector<Eigen::Vector3d> loop;
  for (Index v : ids) loop.push_back(vertices[static_cast<std::size_t>(v)]);
  const Eigen::Vector3d n = newellNormal(loop);
  if (n.isZero()) {
    ++skipped;
    return;
  }
  const PlaneFrame frame = PlaneFrame::of(Plane{n, n.dot(loop.front())}, loop.front());
  Polygon2 shape;
  for (const auto& p : loop) shape.outer.push_back(frame.toPlane(p));
  Triangulation t;
  try {
    t = triangulate(shape);
  } catch (const Error& e) {
    throw e.withContext(fmt::format("polygon {}", polygon));
  }
  // The tessellator adds a vertex only where the polygon's own edges cross.
  if (t.points.size() != loop.size()) {
    throw Error(fmt::format("polygon {} ({} vertices) crosses itself", polygon, ids.size()), ErrorCode::kInvalidFile,
                {.element = static_cast<std::int64_t>(polygon)});
  }
  for (const auto& tri : t.triangles) out.push_back({ids[tri[0]], ids[tri[1]], ids[tri[2]]});
}

// The file's vertices (checked finite) and its polygons as triangles (indices checked).
void meshArrays(const pcl::PolygonMesh& mesh, std::vector<Eigen::Vector3d>& vertices,
                std::vector<std::array<Index, 3>>& triangles, std::size_t& skipped) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  pcl::fromPCLPointCloud2(mesh.cloud, cloud);
  vertices.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = cloud[i].getVector3fMap().cast<double>();
    if (!p.allFinite()) {
      throw Error(fmt::format("vertex {} has a NaN or infinite coordinate ({}, {}, {})", i, p.x(), p.y(), p.z()),
                  ErrorCode::kInvalidFile, {.element = static_cast<std::int64_t>(i)});
    }
    vertices.push_back(p);
  }
  for (std::size_t k = 0; k < mesh.polygons.size(); ++k) {
    std::vector<Index> ids;
    for (const auto v : mesh.polygons[k].vertices) {
      if (v < 0 || static_cast<std::size_t>(v) >= vertices.size()) {
        throw Error(
            fmt::format("polygon {}: vertex index {} out of range (the file has {} vertices)", k, v, vertices.size()),
            ErrorCode::kInvalidFile, {.element = static_cast<std::int64_t>(k)});
      }
      if (ids.empty() || ids.back() != v) ids.push_back(static_cast<Index>(v));  // repeated vertices say nothing
    }
    while (ids.size() > 1 && ids.front() == ids.back()) ids.pop_back();
    if (ids.size() < 3) {
      ++skipped;
    } else if (ids.size() == 3) {
      triangles.push_back({ids[0], ids[1], ids[2]});
    } else {
      triangulatePolygon(vertices, ids, k, triangles, skipped);
    }
  }
}

}  // namespace

BRep importMesh(const std::filesystem::path& path, const MeshImportParams& params, MeshImportStats* stats) {
  checkParams(params);
  const std::string ext = lowerExtension(path);
  if (ext != ".stl" && ext != ".obj" && ext != ".ply") {
    throw Error(fmt::format("{}: unsupported mesh format '{}' (facet imports .stl, .obj and .ply)", path.string(),
                            ext.empty() ? "no extension" : ext),
                ErrorCode::kInvalidArgument);
  }
  try {
    // A bad value inside the file (a NaN vertex, an index out of range) is a bad file: kInvalidFile.
    return core::asFileError([&] {
      const pcl::PolygonMesh mesh = readPolygonMesh(path, ext);
      std::vector<Eigen::Vector3d> vertices;
      std::vector<std::array<Index, 3>> triangles;
      std::size_t skipped = 0;
      meshArrays(mesh, vertices, triangles, skipped);
      if (triangles.empty()) {
        throw Error(fmt::format("no triangles: all {} polygons have fewer than 3 distinct vertices or no area",
                                mesh.polygons.size()),
                    ErrorCode::kInvalidFile);
      }
      MeshImportStats found;
      BRep b = meshToBRep(vertices, triangles, params, &found);
      found.polygons = mesh.polygons.size();
      found.degenerate_triangles += skipped;
      if (stats != nullptr) *stats = found;
      return b;
    });
  } catch (const Error& e) {
    throw e.withContext(path.string());
  }
}

}  // namespace facet::brep
