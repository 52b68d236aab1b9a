// Mesh import (facet/brep/mesh_import.hpp): every database object comes back face for face from its
// STL, OBJ and PLY export; broken meshes are refused with the problem named; windings are repaired;
// units scale; a 5,000-triangle curved model imports quickly.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <string>
#include <system_error>
#include <vector>

#include "facet/brep/io.hpp"
#include "facet/brep/mesh_import.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/core/error.hpp"
#include "facet/sim/objects.hpp"

namespace facet::brep {
namespace {

// A file in the temporary folder that no other test process uses (ctest runs the tests in parallel),
// removed at the end of the scope.
struct TempFile {
  explicit TempFile(const std::string& stem, const std::string& extension) {
    static int counter = 0;
    path = std::filesystem::temp_directory_path() / ("facet_test_import_" + std::to_string(::getpid()) + "_" +
                                                     std::to_string(counter++) + "_" + stem + extension);
  }
  ~TempFile() {
    std::error_code ec;
    std::filesystem::remove(path, ec);
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  std::filesystem::path path;
};

double angleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// The faces of `original` and `imported` match one to one: the same plane, area and centroid, the same
// number of holes and of outer-loop vertices. The mesh formats hold float32 positions (TriangleMesh is
// float): about 4e-9 m of rounding at 0.1 m, which tilts the plane of a 9 mm facet by up to ~1e-6 rad
// and changes its area by ~1e-6; hence 1e-5 for angles and relative areas.
void expectSameFaces(const BRep& original, const BRep& imported, const std::string& what) {
  ASSERT_EQ(imported.faces().size(), original.faces().size()) << what;
  std::vector<char> used(imported.faces().size(), 0);
  for (const Face& f : original.faces()) {
    const Face* match = nullptr;
    for (std::size_t g = 0; g < imported.faces().size() && match == nullptr; ++g) {
      const Face& h = imported.faces()[g];
      if (used[g] == 0 && angleBetween(f.plane.normal, h.plane.normal) < 1e-5 &&
          std::abs(f.plane.offset_m - h.plane.offset_m) < 1e-6 && std::abs(f.area_m2 - h.area_m2) <= 1e-5 * f.area_m2 &&
          (f.centroid - h.centroid).norm() < 1e-6) {
        used[g] = 1;
        match = &h;
      }
    }
    ASSERT_NE(match, nullptr) << what << ": no imported face matches face " << f.id << " (normal "
                              << f.plane.normal.transpose() << ", area " << f.area_m2 << " m²)";
    EXPECT_EQ(match->holes.size(), f.holes.size()) << what << ": face " << f.id;
    EXPECT_EQ(imported.loops()[static_cast<std::size_t>(match->outer)].size,
              original.loops()[static_cast<std::size_t>(f.outer)].size)
        << what << ": face " << f.id << ", outer loop";
  }
}

void expectValidAndClosed(const BRep& b, const std::string& what) {
  const auto violations = b.validate();
  EXPECT_TRUE(violations.empty()) << what << ": " << (violations.empty() ? "" : violations.front().message);
  for (const HalfEdge& h : b.halfedges()) ASSERT_NE(h.twin, kInvalid) << what << ": a half-edge without a twin";
}

// `call` throws facet::Error with `code` and a message containing `fragment`.
void expectRefused(const std::function<void()>& call, ErrorCode code, const std::string& fragment) {
  try {
    call();
    FAIL() << "accepted; expected an error containing: " << fragment;
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), code) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(MeshImport, EveryDatabaseObjectRoundTripsThroughStlAndObj) {
  for (const ObjectModel& model : sim::builtinObjects()) {
    for (const std::string extension : {".stl", ".obj"}) {
      const TempFile file(model.name, extension);
      if (extension == ".stl") {
        exportStl(model.brep, file.path);
      } else {
        exportObj(model.brep, file.path);
      }
      MeshImportStats stats;
      const BRep back = importMesh(file.path, {}, &stats);
      expectSameFaces(model.brep, back, model.name + extension);
      expectValidAndClosed(back, model.name + extension);
      EXPECT_EQ(stats.faces, back.faces().size());
      EXPECT_EQ(stats.reoriented_triangles, 0u) << model.name << extension << ": the export faces outward";
    }
  }
}

TEST(MeshImport, PerFaceColouredPlyRoundTrips) {
  const ObjectDatabase db = sim::builtinObjects();
  for (const std::string name : {"frame_square", "mug"}) {
    const ObjectModel& model = db.at(name);
    const TempFile file(name, ".ply");
    exportPly(model.brep, file.path);
    MeshImportStats stats;
    const BRep back = importMesh(file.path, {}, &stats);
    expectSameFaces(model.brep, back, name + ".ply");
    expectValidAndClosed(back, name + ".ply");
    // exportPly repeats the vertices per triangle (for its colours): welding joins them again.
    EXPECT_EQ(stats.vertices, 3 * stats.triangles);
    EXPECT_LT(stats.welded_vertices, stats.vertices / 3);
  }
}

TEST(MeshImport, TheExtensionDecidesInAnyCase) {
  const ObjectDatabase db = sim::builtinObjects();
  const ObjectModel& cube = db.at("cube_60");
  const TempFile file("cube", ".STL");
  exportStl(cube.brep, file.path);
  expectSameFaces(cube.brep, importMesh(file.path), "cube.STL");
}

// A cube of edge `size` at `origin`: 8 vertices, two triangles per face, wound outward.
struct Mesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<Index, 3>> triangles;
};

Mesh cube(double size, const Eigen::Vector3d& origin = Eigen::Vector3d::Zero()) {
  Mesh m;
  for (int i = 0; i < 8; ++i) m.vertices.push_back(origin + size * Eigen::Vector3d(i & 1, (i >> 1) & 1, (i >> 2) & 1));
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.triangles.push_back({q[0], q[1], q[2]});
    m.triangles.push_back({q[0], q[2], q[3]});
  }
  return m;
}

// The faces of a cube of edge `size` about `centre`: 6 squares, facing outward.
void expectCube(const BRep& b, double size, const Eigen::Vector3d& centre) {
  ASSERT_EQ(b.faces().size(), 6u);
  for (const Face& f : b.faces()) {
    EXPECT_NEAR(f.area_m2, size * size, 1e-12 * size * size);
    EXPECT_EQ(b.loops()[static_cast<std::size_t>(f.outer)].size, 4);
    EXPECT_GT(f.plane.normal.dot(f.centroid - centre), 0.49 * size) << "face " << f.id << " faces inward";
  }
  expectValidAndClosed(b, "cube");
}

TEST(MeshImport, CubeFromMemoryWithFacesNumberedByArea) {
  const Mesh m = cube(0.05);
  MeshImportStats stats;
  const BRep b = meshToBRep(m.vertices, m.triangles, {}, &stats);
  expectCube(b, 0.05, Eigen::Vector3d::Constant(0.025));
  for (std::size_t i = 0; i < b.faces().size(); ++i) EXPECT_EQ(b.faces()[i].id, i + 1);
  EXPECT_EQ(stats.triangles, 12u);
  EXPECT_EQ(stats.welded_vertices, 8u);
  EXPECT_EQ(stats.degenerate_triangles, 0u);
  EXPECT_EQ(stats.reoriented_triangles, 0u);
  EXPECT_EQ(stats.holes, 0u);
}

TEST(MeshImport, InconsistentWindingIsRepaired) {
  Mesh m = cube(0.05);
  std::swap(m.triangles[5][1], m.triangles[5][2]);
  MeshImportStats stats;
  expectCube(meshToBRep(m.vertices, m.triangles, {}, &stats), 0.05, Eigen::Vector3d::Constant(0.025));
  EXPECT_EQ(stats.reoriented_triangles, 1u);
}

TEST(MeshImport, InsideOutMeshImportsWithOutwardNormals) {
  Mesh m = cube(0.05);
  for (auto& t : m.triangles) std::swap(t[1], t[2]);
  MeshImportStats stats;
  expectCube(meshToBRep(m.vertices, m.triangles, {}, &stats), 0.05, Eigen::Vector3d::Constant(0.025));
  EXPECT_EQ(stats.reoriented_triangles, 12u);
}

// Each face split into a 3 x 3 grid: the vertices on the cube's edges are met by two faces only and go,
// the ones inside a face belong to no loop. Six squares come back.
TEST(MeshImport, SubdividedFacesComeBackAsSquares) {
  Mesh m;
  const int n = 3;
  const double size = 0.06;
  auto vertex = [&](const Eigen::Vector3d& p) {
    m.vertices.push_back(p);
    return static_cast<Index>(m.vertices.size() - 1);
  };
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      // u × v points out of the cube on this side.
      Eigen::Vector3d u = Eigen::Vector3d::Unit((axis + 1) % 3), v = Eigen::Vector3d::Unit((axis + 2) % 3);
      if (side == 0) std::swap(u, v);
      const Eigen::Vector3d base = (side * size) * Eigen::Vector3d::Unit(axis);
      std::vector<Index> grid;
      for (int i = 0; i <= n; ++i) {
        for (int j = 0; j <= n; ++j) grid.push_back(vertex(base + (size / n) * (u * double(i) + v * double(j))));
      }
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          const Index a = grid[i * (n + 1) + j], b = grid[(i + 1) * (n + 1) + j];
          const Index c = grid[(i + 1) * (n + 1) + j + 1], d = grid[i * (n + 1) + j + 1];
          m.triangles.push_back({a, b, c});
          m.triangles.push_back({a, c, d});
        }
      }
    }
  }
  MeshImportStats stats;
  expectCube(meshToBRep(m.vertices, m.triangles, {}, &stats), size, Eigen::Vector3d::Constant(size / 2));
  EXPECT_EQ(stats.welded_vertices, 6u * 16u - 12u * 2u - 8u * 2u);  // shared edge and corner vertices welded
}

// A polygon file: an L-shaped prism whose top and bottom are concave hexagons (triangulated in their
// plane) and whose sides are quads.
TEST(MeshImport, ObjPolygonsAreTriangulatedInTheirPlane) {
  const TempFile file("l_prism", ".obj");
  {
    std::ofstream obj(file.path);
    // Footprint (2 cm units), counter-clockwise, starting at a corner a fan from which would fold.
    const double xy[6][2] = {{2, 1}, {1, 1}, {1, 2}, {0, 2}, {0, 0}, {2, 0}};
    for (int z = 0; z < 2; ++z) {
      for (const auto& q : xy) obj << "v " << 0.02 * q[0] << ' ' << 0.02 * q[1] << ' ' << 0.02 * z << '\n';
    }
    obj << "f 7 8 9 10 11 12\nf 6 5 4 3 2 1\n";  // top up, bottom down
    for (int i = 0; i < 6; ++i) {
      const int j = (i + 1) % 6;
      obj << "f " << i + 1 << ' ' << j + 1 << ' ' << j + 7 << ' ' << i + 7 << '\n';
    }
  }
  MeshImportStats stats;
  const BRep b = importMesh(file.path, {}, &stats);
  EXPECT_EQ(stats.polygons, 8u);
  EXPECT_EQ(stats.triangles, 2u * 4u + 6u * 2u);
  ASSERT_EQ(b.faces().size(), 8u);
  // The largest face is the top or the bottom (the sides are at most 4 x 2 cm): 3 squares of 2 cm, 6 vertices.
  EXPECT_NEAR(b.faces()[0].area_m2, 3 * 0.02 * 0.02, 1e-9);
  EXPECT_EQ(b.loops()[static_cast<std::size_t>(b.faces()[0].outer)].size, 6);
  expectValidAndClosed(b, "l_prism.obj");
}

TEST(MeshImport, BrokenMeshesAreRefusedNamingTheProblem) {
  Mesh open = cube(0.05);
  open.triangles.pop_back();
  expectRefused([&] { (void)meshToBRep(open.vertices, open.triangles); }, ErrorCode::kInvalidModel,
                "the mesh is not closed: 3 edges belong to one triangle only, e.g. the edge from (");

  // Two cubes sharing one edge: four triangles on it.
  Mesh pair = cube(0.05);
  const Mesh second = cube(0.05, Eigen::Vector3d(0.05, 0.05, 0));
  for (auto t : second.triangles) {
    for (Index& v : t) v += 8;
    pair.triangles.push_back(t);
  }
  pair.vertices.insert(pair.vertices.end(), second.vertices.begin(), second.vertices.end());
  expectRefused([&] { (void)meshToBRep(pair.vertices, pair.triangles); }, ErrorCode::kInvalidModel,
                "the mesh is not manifold: 1 edge is shared by more than two triangles (4 triangles share the edge");

  // The same two cubes apart.
  for (std::size_t v = 8; v < 16; ++v) pair.vertices[v].x() += 0.1;
  expectRefused([&] { (void)meshToBRep(pair.vertices, pair.triangles); }, ErrorCode::kInvalidModel,
                "the mesh has 2 separate parts; import one solid per file");

  // A closed cube with its corner (1, 1, 1) pushed through the bottom face: the top face's triangle
  // (4, 7, 6) crosses the bottom's (0, 3, 1), which shares no vertex with it.
  Mesh dented = cube(0.05);
  dented.vertices[7] = 0.05 * Eigen::Vector3d(0.6, 0.4, -0.5);
  expectRefused([&] { (void)meshToBRep(dented.vertices, dented.triangles); }, ErrorCode::kInvalidModel,
                "the mesh intersects itself: triangles ");

  // Two triangles back to back: closed and oriented, but flat.
  const std::vector<Eigen::Vector3d> flat{{0, 0, 0}, {0.05, 0, 0}, {0, 0.05, 0}};
  const std::vector<std::array<Index, 3>> sheet{{0, 1, 2}, {0, 2, 1}};
  expectRefused([&] { (void)meshToBRep(flat, sheet); }, ErrorCode::kInvalidModel, "the mesh encloses no volume");

  Mesh nan = cube(0.05);
  nan.vertices[3].y() = std::nan("");
  expectRefused([&] { (void)meshToBRep(nan.vertices, nan.triangles); }, ErrorCode::kInvalidArgument, "mesh vertex 3 (");
  const std::vector<std::array<Index, 3>> beyond{{0, 1, 8}};
  expectRefused([&] { (void)meshToBRep(open.vertices, beyond); }, ErrorCode::kInvalidArgument,
                "mesh triangle 0: vertex index 8 out of range");
}

TEST(MeshImport, BadFilesAreRefusedNamingTheFile) {
  expectRefused([] { (void)importMesh("model.step"); }, ErrorCode::kInvalidArgument,
                "model.step: unsupported mesh format '.step' (facet imports .stl, .obj and .ply)");
  const TempFile missing("missing", ".stl");
  expectRefused([&] { (void)importMesh(missing.path); }, ErrorCode::kInvalidFile,
                missing.path.string() + ": cannot open file");
  const TempFile empty("empty", ".stl");
  std::ofstream(empty.path).close();
  expectRefused([&] { (void)importMesh(empty.path); }, ErrorCode::kInvalidFile, "no triangles");
  const TempFile garbage("garbage", ".stl");
  std::ofstream(garbage.path) << "this is not a mesh\n";
  expectRefused([&] { (void)importMesh(garbage.path); }, ErrorCode::kInvalidFile, "no triangles");
  MeshImportParams bad;
  bad.scale = 0;
  expectRefused([&] { (void)importMesh(garbage.path, bad); }, ErrorCode::kInvalidArgument, "scale = 0");
}

TEST(MeshImport, ScaleTurnsFileUnitsIntoMetres) {
  // The database's 60 mm cube, exported in millimetres and read back with scale 0.001.
  const ObjectDatabase db = sim::builtinObjects();
  const ObjectModel& cube_60 = db.at("cube_60");
  const TempFile file("cube_mm", ".stl");
  exportStl(BRep::build(shapes::box({60.0, 60.0, 60.0})), file.path);
  MeshImportParams mm;
  mm.scale = 0.001;
  expectSameFaces(cube_60.brep, importMesh(file.path, mm), "cube_mm.stl");

  // From memory: the same triangles at scale 0.001 have faces 10⁶ times smaller.
  const Mesh m = cube(60);
  const BRep metres = meshToBRep(m.vertices, m.triangles);
  const BRep scaled = meshToBRep(m.vertices, m.triangles, mm);
  ASSERT_EQ(scaled.faces().size(), metres.faces().size());
  for (std::size_t f = 0; f < scaled.faces().size(); ++f) {
    EXPECT_NEAR(scaled.faces()[f].area_m2 / metres.faces()[f].area_m2, 1e-6, 1e-15);
  }
}

// A sphere's middle between the polar angles π/8 and 7π/8 (64 sectors, 38 bands), closed by two flat
// 64-gon caps: 4,992 triangles. Neighbouring quads are planar trapezoids at least 2° apart: each comes
// back as a face of 4 vertices, each cap's fan as one 64-gon.
TEST(MeshImport, CurvedModelOfFiveThousandTrianglesKeepsItsFacetsQuickly) {
  const int sectors = 64, bands = 38;
  const double r = 0.05;
  Mesh m;
  for (int i = 0; i <= bands; ++i) {
    const double polar = std::numbers::pi / 8 + (0.75 * std::numbers::pi) * i / bands;
    for (int j = 0; j < sectors; ++j) {
      const double azimuth = 2 * std::numbers::pi * j / sectors;
      m.vertices.emplace_back(r * std::sin(polar) * std::cos(azimuth), r * std::sin(polar) * std::sin(azimuth),
                              r * std::cos(polar));
    }
  }
  auto ring = [&](int i, int j) { return static_cast<Index>(i * sectors + (j % sectors)); };
  m.vertices.emplace_back(0.0, 0.0, m.vertices[0].z());  // the caps' centres
  m.vertices.emplace_back(0.0, 0.0, m.vertices[static_cast<std::size_t>(ring(bands, 0))].z());
  const auto top = static_cast<Index>(m.vertices.size() - 2), bottom = static_cast<Index>(m.vertices.size() - 1);
  for (int j = 0; j < sectors; ++j) {
    m.triangles.push_back({top, ring(0, j), ring(0, j + 1)});
    m.triangles.push_back({bottom, ring(bands, j + 1), ring(bands, j)});
    for (int i = 0; i < bands; ++i) {
      m.triangles.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      m.triangles.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  }
  ASSERT_EQ(m.triangles.size(), 4992u);
  const auto start = std::chrono::steady_clock::now();
  MeshImportStats stats;
  const BRep b = meshToBRep(m.vertices, m.triangles, {}, &stats);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(b.faces().size(), static_cast<std::size_t>(2 + bands * sectors));
  std::size_t quads = 0;
  for (const Face& f : b.faces()) quads += b.loops()[static_cast<std::size_t>(f.outer)].size == 4 ? 1 : 0;
  EXPECT_EQ(quads, static_cast<std::size_t>(bands * sectors));
  EXPECT_EQ(b.loops()[static_cast<std::size_t>(b.faces()[0].outer)].size, sectors);  // a cap is the largest
  EXPECT_EQ(stats.reoriented_triangles, 0u);
  expectValidAndClosed(b, "sphere");
#ifndef FACET_SANITIZED
  EXPECT_LT(seconds, 0.5) << "importing 4,992 triangles took " << seconds << " s";
#endif
  (void)seconds;
}

}  // namespace
}  // namespace facet::brep
