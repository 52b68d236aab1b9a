// The scene as the recogniser reads it (detail::sceneOf): per face its border points (and, where the
// view's measured depth is at hand, which of them the view lost the face at), interior samples, and
// where the working surface was measured.
#include "recog/internal.hpp"

#include "facet/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace facet::recog {
namespace {

using detail::SceneFace;

// Rasterises the working-surface faces (even-odd over each face's rings) into 5 mm cells in the
// plane frame of the first.
detail::TableRaster rasterise(const brep::BRep& brep, const std::vector<brep::Index>& faces) {
  detail::TableRaster r;
  std::vector<brep::Polygon2> polygons;
  r.frame = brep::facePolygon(brep, faces.front()).frame;
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (brep::Index f : faces) {
    brep::Polygon2 p = brep::projectedPolygon(brep, brep.faces()[static_cast<std::size_t>(f)], r.frame);
    for (const auto& q : p.outer) {
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
    polygons.push_back(std::move(p));
  }
  r.min = lo;
  r.width = std::min(2000, static_cast<int>(std::ceil((hi.x() - lo.x()) / r.cell_m)) + 1);
  r.height = std::min(2000, static_cast<int>(std::ceil((hi.y() - lo.y()) / r.cell_m)) + 1);
  r.measured.assign(static_cast<std::size_t>(r.width) * static_cast<std::size_t>(r.height), 0);
  std::vector<double> xs;
  for (const auto& polygon : polygons) {
    std::vector<const brep::Ring2*> rings{&polygon.outer};
    for (const auto& h : polygon.holes) rings.push_back(&h);
    for (int j = 0; j < r.height; ++j) {
      const double y = lo.y() + (j + 0.5) * r.cell_m;
      xs.clear();
      for (const auto* ring : rings) {
        for (std::size_t k = 0; k < ring->size(); ++k) {
          const Eigen::Vector2d a = (*ring)[k], b = (*ring)[(k + 1) % ring->size()];
          if ((a.y() <= y) == (b.y() <= y)) continue;
          xs.push_back(a.x() + (y - a.y()) / (b.y() - a.y()) * (b.x() - a.x()));
        }
      }
      std::sort(xs.begin(), xs.end());
      for (std::size_t k = 0; k + 1 < xs.size(); k += 2) {
        const int i0 = std::max(0, static_cast<int>(std::ceil((xs[k] - lo.x()) / r.cell_m - 0.5)));
        const int i1 = std::min(r.width - 1, static_cast<int>(std::floor((xs[k + 1] - lo.x()) / r.cell_m - 0.5)));
        for (int i = i0; i <= i1; ++i)
          r.measured[static_cast<std::size_t>(j) * static_cast<std::size_t>(r.width) + static_cast<std::size_t>(i)] = 1;
      }
    }
  }
  return r;
}

// A border point's cut test (SceneFace::cut) reads the depth this far inside and beyond it along the
// face's plane (past the border a reconstruction loses, boundary_inset_m, and the sensor's mixed
// pixels), and a surface counts as in front of the plane when it is kCutGap_m nearer the camera.
constexpr double kCutReach_m = 0.008, kCutGap_m = 0.01;

// Whether the view lost the face at border point p, whose outward direction in the face's plane is o
// (SceneFace::cut).
bool cutAt(const Eigen::Vector3d& p, const Eigen::Vector3d& o, const ViewEvidence& view,
           const Eigen::Isometry3d& T_cam_world) {
  const sensor::PinholeCamera& cam = view.camera;
  // The measured depth at x's pixel less x's depth; NaN where nothing was measured, +inf off the grid.
  const auto offset = [&](const Eigen::Vector3d& x) {
    const Eigen::Vector3d q = T_cam_world * x;
    if (q.z() <= 1e-3) return std::numeric_limits<double>::infinity();
    const long i = std::lround(cam.fx * q.x() / q.z() + cam.cx), j = std::lround(cam.fy * q.y() / q.z() + cam.cy);
    if (i < 0 || j < 0 || i >= cam.width || j >= cam.height) return std::numeric_limits<double>::infinity();
    return static_cast<double>(view.measured_depth[static_cast<std::size_t>(j) * static_cast<std::size_t>(cam.width) +
                                                   static_cast<std::size_t>(i)]) -
           q.z();
  };
  const double inside = offset(p - kCutReach_m * o);
  if (!(std::abs(inside) <= kCutGap_m)) return false;
  for (const double reach : {kCutReach_m, 2.0 * kCutReach_m}) {
    const double beyond = offset(p + reach * o);
    if (beyond < -kCutGap_m || beyond == std::numeric_limits<double>::infinity()) return true;
  }
  return false;
}

SceneFace sceneFace(const brep::BRep& brep, std::size_t index, const ViewEvidence* view) {
  const brep::Face& f = brep.faces()[index];
  SceneFace s;
  s.id = f.id;
  s.plane = f.plane;
  s.area_m2 = f.area_m2;
  s.centroid = f.centroid;
  s.outer = brep.loopPoints(f.outer);
  for (brep::Index h : f.holes) s.holes.push_back(brep.loopPoints(h));
  for (const auto& p : s.outer) s.radius_m = std::max(s.radius_m, (p - s.centroid).norm());
  // Border points evenly along the loops (every 5 mm or more, at most ~96): each edge of the face
  // then pulls on its model edge, whatever the vertex count of the reconstructed loop.
  double perimeter = 0.0;
  auto loops = s.holes;
  loops.insert(loops.begin(), s.outer);
  for (const auto& loop : loops) {
    for (std::size_t k = 0; k < loop.size(); ++k) perimeter += (loop[(k + 1) % loop.size()] - loop[k]).norm();
  }
  const double spacing = std::max(0.005, perimeter / 96.0);
  const bool depth = detail::withDepth(view);
  const Eigen::Isometry3d T_cam_world = depth ? view->T_world_cam.inverse() : Eigen::Isometry3d::Identity();
  for (std::size_t l = 0; l < loops.size(); ++l) {
    const auto& loop = loops[l];
    // The face lies left of an edge of its outer loop where that runs counter-clockwise about the
    // normal, right of an edge of a hole that does: (b - a) × normal points out of it, or into it.
    double turn = 0.0;
    for (std::size_t k = 0; k < loop.size(); ++k)
      turn += loop[k].cross(loop[(k + 1) % loop.size()]).dot(s.plane.normal);
    const double out = (turn > 0) == (l == 0) ? 1.0 : -1.0;
    double carry = 0.0;
    for (std::size_t k = 0; k < loop.size(); ++k) {
      const Eigen::Vector3d a = loop[k], b = loop[(k + 1) % loop.size()];
      const double len = (b - a).norm();
      const Eigen::Vector3d o = out * (b - a).cross(s.plane.normal).normalized();
      for (double t = carry; t < len; t += spacing) {
        s.points.push_back(a + (t / len) * (b - a));
        if (depth) s.cut.push_back(cutAt(s.points.back(), o, *view, T_cam_world) ? 1 : 0);
      }
      carry = std::fmod(carry + std::ceil(std::max(0.0, len - carry) / spacing) * spacing - len, spacing);
      if (carry < 0) carry = 0;
    }
  }
  for (const auto& p : s.points) {
    for (const auto& q : s.points) s.diameter_m = std::max(s.diameter_m, (p - q).norm());
  }
  // Interior samples on a grid of at most ~300 points, at least 1 cm apart.
  const brep::FacePolygon fp = brep::facePolygon(brep, static_cast<brep::Index>(index));
  Eigen::Vector2d lo = fp.polygon.outer.front(), hi = lo;
  for (const auto& q : fp.polygon.outer) {
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  const double step_m = std::max(0.01, std::sqrt(f.area_m2 / 300.0));
  for (double x = lo.x() + 0.5 * step_m; x < hi.x(); x += step_m) {
    for (double y = lo.y() + 0.5 * step_m; y < hi.y(); y += step_m) {
      if (brep::contains(fp.polygon, {x, y})) s.samples.push_back(fp.frame.toWorld({x, y}));
    }
  }
  return s;
}

}  // namespace

namespace detail {

Scene sceneOf(const brep::BRep& brep, const std::optional<brep::Plane>& table, const ViewEvidence* view) {
  const auto violations = brep.validate();
  if (!violations.empty())
    throw Error(fmt::format("recognize: the scene B-Rep is not valid: {}", violations.front().message),
                ErrorCode::kInvalidModel);
  Scene scene;
  scene.table = table;
  if (!scene.table) {
    for (const auto& f : brep.faces()) {
      if (f.working_surface) {
        scene.table = f.plane;
        break;
      }
    }
  }
  std::vector<brep::Index> tables;
  for (std::size_t i = 0; i < brep.faces().size(); ++i) {
    SceneFace s = sceneFace(brep, i, view);
    const brep::Face& f = brep.faces()[i];
    s.table = f.working_surface ||
              (scene.table && f.area_m2 > 0.05 && f.plane.normal.dot(scene.table->normal) > std::cos(0.087) &&
               std::abs(scene.table->signedDistance(f.centroid)) < 0.01);
    // Only a measured table says where nothing stands: it has holes where objects hide it. A
    // working surface without holes is the prior the tracker seeds its world with.
    if (s.table && !f.holes.empty()) tables.push_back(static_cast<brep::Index>(i));
    scene.faces.push_back(std::move(s));
  }
  if (!tables.empty()) scene.table_raster = rasterise(brep, tables);
  return scene;
}

}  // namespace detail

}  // namespace facet::recog
