#include "facet/brep/shapes.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "facet/core/error.hpp"

namespace facet::brep::shapes {
namespace {

Ring2 oriented(Ring2 ring, bool ccw) {
  if ((signedArea(ring) > 0) != ccw) std::reverse(ring.begin(), ring.end());
  return ring;
}

Eigen::Vector3d lift(const Eigen::Isometry3d& T, const Eigen::Vector2d& q, double z) {
  return T * Eigen::Vector3d(q.x(), q.y(), z);
}

FaceInput planarFace(const Eigen::Isometry3d& T, const Eigen::Vector3d& n_object, std::vector<Eigen::Vector3d> outer) {
  FaceInput f;
  const Eigen::Vector3d n = T.linear() * n_object;
  f.plane = Plane{n, outer.empty() ? 0.0 : n.dot(outer.front())};
  f.outer = std::move(outer);
  return f;
}

// Wall quads of one ring; with outer rings counter-clockwise and holes clockwise, the right-hand
// side of every edge is outside the material.
void addWalls(const Ring2& ring, double h, const Eigen::Isometry3d& T, std::vector<FaceInput>& faces) {
  for (std::size_t i = 0; i < ring.size(); ++i) {
    const Eigen::Vector2d& a = ring[i];
    const Eigen::Vector2d& b = ring[(i + 1) % ring.size()];
    const Eigen::Vector2d d = (b - a).normalized();
    faces.push_back(planarFace(T, Eigen::Vector3d(d.y(), -d.x(), 0.0),
                               {lift(T, a, 0), lift(T, b, 0), lift(T, b, h), lift(T, a, h)}));
  }
}

}  // namespace

std::vector<FaceInput> prism(const Polygon2& footprint, double height_m, const Eigen::Isometry3d& T, bool with_bottom) {
  if (!(height_m > 0)) throw Error(fmt::format("prism: height {} m must be positive", height_m));
  if (footprint.outer.size() < 3) throw Error("prism: footprint needs at least 3 vertices");
  Polygon2 fp{oriented(footprint.outer, true), {}};
  for (const auto& h : footprint.holes) fp.holes.push_back(oriented(h, false));
  std::vector<FaceInput> faces;
  FaceInput top = planarFace(T, Eigen::Vector3d::UnitZ(), {});
  for (const auto& q : fp.outer) top.outer.push_back(lift(T, q, height_m));
  for (const auto& h : fp.holes) {
    top.holes.emplace_back();
    for (const auto& q : h) top.holes.back().push_back(lift(T, q, height_m));
  }
  top.plane->offset_m = top.plane->normal.dot(top.outer.front());
  faces.push_back(top);
  if (with_bottom) {
    FaceInput bottom = top;
    bottom.plane = Plane{-top.plane->normal, -top.plane->normal.dot(lift(T, fp.outer[0], 0))};
    for (auto& p : bottom.outer) p -= height_m * top.plane->normal;
    for (auto& h : bottom.holes) {
      for (auto& p : h) p -= height_m * top.plane->normal;
    }
    faces.push_back(bottom);
  }
  addWalls(fp.outer, height_m, T, faces);
  for (const auto& h : fp.holes) addWalls(h, height_m, T, faces);
  return faces;
}

std::vector<FaceInput> box(const Eigen::Vector3d& size_m, const Eigen::Isometry3d& T, bool with_bottom) {
  if (!(size_m.minCoeff() > 0)) throw Error("box: every side must be positive");
  return prism(Polygon2{rectangle(size_m.x(), size_m.y()), {}}, size_m.z(), T, with_bottom);
}

Ring2 regularPolygon(int sides, double r) {
  if (sides < 3) throw Error(fmt::format("regularPolygon: {} sides, at least 3 needed", sides));
  Ring2 ring;
  for (int i = 0; i < sides; ++i) {
    const double a = 2.0 * std::numbers::pi * i / sides;
    ring.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  return ring;
}

Ring2 rectangle(double x, double y) { return {{-x / 2, -y / 2}, {x / 2, -y / 2}, {x / 2, y / 2}, {-x / 2, y / 2}}; }

Ring2 lShape(double w, double d, double t) {
  return {{-w / 2, -d / 2},         {w / 2, -d / 2},     {w / 2, -d / 2 + t},
          {-w / 2 + t, -d / 2 + t}, {-w / 2 + t, d / 2}, {-w / 2, d / 2}};
}

Ring2 tShape(double w, double d, double t) {
  return {{-t / 2, -d / 2}, {t / 2, -d / 2}, {t / 2, d / 2 - t},  {w / 2, d / 2 - t},
          {w / 2, d / 2},   {-w / 2, d / 2}, {-w / 2, d / 2 - t}, {-t / 2, d / 2 - t}};
}

Ring2 uShape(double w, double d, double t) {
  return {{-w / 2, -d / 2},        {w / 2, -d / 2},          {w / 2, d / 2},      {w / 2 - t, d / 2},
          {w / 2 - t, -d / 2 + t}, {-w / 2 + t, -d / 2 + t}, {-w / 2 + t, d / 2}, {-w / 2, d / 2}};
}

std::vector<FaceInput> tableScene(double table_x, double table_y, const std::vector<TableObject>& objects) {
  if (!(table_x > 0 && table_y > 0)) throw Error("tableScene: table size must be positive");
  FaceInput table;
  table.plane = Plane{Eigen::Vector3d::UnitZ(), 0.0};
  table.working_surface = true;
  for (const auto& q : rectangle(table_x, table_y)) table.outer.emplace_back(q.x(), q.y(), 0.0);
  std::vector<FaceInput> faces;
  std::vector<FaceInput> islands;
  for (const TableObject& o : objects) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(o.x_m, o.y_m, 0.0);
    T.linear() = Eigen::AngleAxisd(o.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    std::vector<FaceInput> solid = prism(o.footprint, o.height_m, T, false);
    for (auto& f : solid) f.hypothesis = o.hypothesis;
    faces.insert(faces.end(), solid.begin(), solid.end());
    // The table's hole is the footprint's outer ring; inside a through hole the table shows again.
    std::vector<Eigen::Vector3d> hole;
    for (const auto& q : o.footprint.outer) hole.push_back(lift(T, q, 0.0));
    table.holes.push_back(std::move(hole));
    for (const auto& h : o.footprint.holes) {
      FaceInput island;
      island.plane = table.plane;
      island.working_surface = true;
      for (const auto& q : h) island.outer.push_back(lift(T, q, 0.0));
      islands.push_back(std::move(island));
    }
  }
  std::vector<FaceInput> out{table};
  out.insert(out.end(), islands.begin(), islands.end());
  out.insert(out.end(), faces.begin(), faces.end());
  return out;
}

std::vector<TableObject> sampleObjects() {
  std::vector<TableObject> objects;
  objects.push_back({Polygon2{rectangle(0.20, 0.15), {}}, 0.12, -0.30, 0.10, 0.3, std::nullopt});
  objects.push_back({Polygon2{rectangle(0.10, 0.10), {}}, 0.25, 0.05, -0.15, -0.5, std::nullopt});
  objects.push_back({Polygon2{rectangle(0.30, 0.08), {}}, 0.06, 0.30, 0.20, 0.0, std::nullopt});
  objects.push_back({Polygon2{lShape(0.16, 0.12, 0.05), {}}, 0.08, -0.35, -0.22, 1.0, std::nullopt});
  objects.push_back({Polygon2{rectangle(0.16, 0.16), {rectangle(0.08, 0.08)}}, 0.05, 0.35, -0.15, 0.2, std::nullopt});
  return objects;
}

}  // namespace facet::brep::shapes
