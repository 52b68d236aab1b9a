// The offline index of one model: faces with their polygons, seed pairs and top edges (one per
// orbit of the symmetry group), the mesh for inside tests.
#include "recog/internal.hpp"

#include <algorithm>
#include <cmath>

namespace facet::recog::detail {
namespace {

constexpr double kExact = 1e-6;

// The face a symmetry maps face i onto.
int imageOf(const Model& m, const Eigen::Isometry3d& S, int i) {
  const ModelFace& f = m.faces[static_cast<std::size_t>(i)];
  const Eigen::Vector3d n = S.linear() * f.plane.normal, c = S * f.centroid;
  for (std::size_t j = 0; j < m.faces.size(); ++j) {
    if ((m.faces[j].plane.normal - n).norm() < kExact && (m.faces[j].centroid - c).norm() < kExact)
      return static_cast<int>(j);
  }
  return -1;
}

double boundaryGap(const ModelFace& a, const ModelFace& b) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& p : a.outer) {
    for (const auto& q : b.outer) best = std::min(best, (p - q).norm());
  }
  return best;
}

int convexity(const brep::Plane& pa, const Eigen::Vector3d& ca, const brep::Plane& pb, const Eigen::Vector3d& cb) {
  return (pa.signedDistance(cb) < 0 ? 1 : 0) | (pb.signedDistance(ca) < 0 ? 2 : 0);
}

// Per vertex of a ring, the sine of the turn between the edges into and out of it (1 when they turn
// by a right angle or more).
std::vector<double> turnSines(const brep::Ring2& r) {
  std::vector<double> out(r.size(), 1.0);
  for (std::size_t i = 0, n = r.size(); i < n; ++i) {
    const Eigen::Vector2d e0 = r[i] - r[(i + n - 1) % n], e1 = r[(i + 1) % n] - r[i];
    const double lengths = e0.norm() * e1.norm();
    if (e0.dot(e1) > 0 && lengths > 1e-18) out[i] = std::abs(e0.x() * e1.y() - e0.y() * e1.x()) / lengths;
  }
  return out;
}

void indexFaces(Model& m) {
  const brep::BRep& b = m.model->brep;
  for (std::size_t i = 0; i < b.faces().size(); ++i) {
    const brep::Face& f = b.faces()[i];
    ModelFace mf;
    mf.id = f.id;
    mf.plane = f.plane;
    mf.area_m2 = f.area_m2;
    mf.centroid = f.centroid;
    mf.polygon = brep::facePolygon(b, static_cast<brep::Index>(i));
    mf.turn_sin.push_back(turnSines(mf.polygon.polygon.outer));
    for (const auto& h : mf.polygon.polygon.holes) mf.turn_sin.push_back(turnSines(h));
    mf.outer = b.loopPoints(f.outer);
    for (const auto& p : mf.outer) {
      for (const auto& q : mf.outer) mf.diameter_m = std::max(mf.diameter_m, (p - q).norm());
    }
    mf.bottom = f.plane.normal.z() < -1.0 + 1e-6 && std::abs(f.plane.offset_m) < 1e-6;
    if (!mf.bottom) m.visible_area_m2 += f.area_m2;
    m.faces.push_back(std::move(mf));
  }
}

// The faces of a tessellated curved surface (a can's side) that meet at a small angle: one
// reconstructed patch runs over several of them.
void indexSmooth(Model& m, const RecognizerParams& params) {
  const brep::BRep& b = m.model->brep;
  const double cos_max = std::cos(2.0 * params.normal_angle_max_rad);
  for (std::size_t i = 0; i < m.faces.size(); ++i) {
    ModelFace& f = m.faces[i];
    f.span_area_m2 = f.area_m2;
    for (std::size_t j = 0; j < m.faces.size(); ++j) {
      const ModelFace& g = m.faces[j];
      if (j == i || f.bottom || g.bottom || f.plane.normal.dot(g.plane.normal) < cos_max || !b.neighbor(f.id, g.id))
        continue;
      f.smooth.push_back(static_cast<int>(j));
      f.span_area_m2 += g.area_m2;
    }
    auto shared = [&](const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
      const Eigen::Vector3d a = f.polygon.frame.toWorld(p), c = f.polygon.frame.toWorld(q);
      return std::any_of(f.smooth.begin(), f.smooth.end(), [&](int j) {
        const auto& o = m.faces[static_cast<std::size_t>(j)].outer;
        const auto near = [&](const Eigen::Vector3d& x) {
          return std::any_of(o.begin(), o.end(), [&](const Eigen::Vector3d& y) { return (x - y).norm() < kExact; });
        };
        return near(a) && near(c);
      });
    };
    auto ring = [&](const brep::Ring2& r) {
      std::vector<char> open(r.size(), 0);
      for (std::size_t k = 0; k < r.size() && !f.smooth.empty(); ++k)
        open[k] = shared(r[(k + r.size() - 1) % r.size()], r[k]);
      f.smooth_edge.push_back(std::move(open));
    };
    ring(f.polygon.polygon.outer);
    for (const auto& h : f.polygon.polygon.holes) ring(h);
  }
}

// Pairs of neighbouring non-parallel faces, one per orbit.
void indexPairs(Model& m, const RecognizerParams& params) {
  const brep::BRep& b = m.model->brep;
  std::vector<std::pair<int, int>> kept;
  auto known = [&](int a, int c) {
    for (const auto& S : m.symmetries) {
      const int ia = imageOf(m, S, a), ic = imageOf(m, S, c);
      if (std::find(kept.begin(), kept.end(), std::make_pair(ia, ic)) != kept.end()) return true;
      if (std::find(kept.begin(), kept.end(), std::make_pair(ic, ia)) != kept.end())
        return true;  // scenes try both orders
    }
    return false;
  };
  const int n = static_cast<int>(m.faces.size());
  for (int a = 0; a < n; ++a) {
    for (int c = 0; c < n; ++c) {
      if (a == c) continue;
      const ModelFace &fa = m.faces[static_cast<std::size_t>(a)], &fc = m.faces[static_cast<std::size_t>(c)];
      const double angle = std::acos(std::clamp(fa.plane.normal.dot(fc.plane.normal), -1.0, 1.0));
      if (angle < params.min_pair_angle_rad || angle > std::numbers::pi - params.min_pair_angle_rad) continue;
      if (!b.neighbor(fa.id, fc.id) && boundaryGap(fa, fc) > params.neighbour_gap_m) continue;
      if (known(a, c)) continue;
      kept.emplace_back(a, c);
      m.pairs.push_back({a, c, angle, convexity(fa.plane, fa.centroid, fc.plane, fc.centroid)});
    }
  }
}

// Outer edges of the upward faces, one per orbit (an edge is told by its midpoint and direction).
void indexTopEdges(Model& m) {
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> kept;  // midpoint, direction
  for (std::size_t i = 0; i < m.faces.size(); ++i) {
    const ModelFace& f = m.faces[i];
    if (f.plane.normal.z() < 1.0 - 1e-6) continue;
    for (std::size_t k = 0; k < f.outer.size(); ++k) {
      const Eigen::Vector3d p0 = f.outer[k], p1 = f.outer[(k + 1) % f.outer.size()];
      if ((p1 - p0).norm() < 0.01) continue;
      bool seen = false;
      for (const auto& S : m.symmetries) {
        const Eigen::Vector3d mid = S * (0.5 * (p0 + p1)), dir = S.linear() * (p1 - p0).normalized();
        for (const auto& [km, kd] : kept) seen = seen || ((km - mid).norm() < kExact && (kd - dir).norm() < kExact);
      }
      if (seen) continue;
      kept.emplace_back(0.5 * (p0 + p1), (p1 - p0).normalized());
      m.top_edges.push_back({static_cast<int>(i), p0, p1});
    }
  }
}

// Samples of the bottom face on a 1 cm grid, more than inside_tol from its border: where no table
// can be measured while the model stands there.
void indexFootprint(Model& m, const RecognizerParams& params) {
  for (const auto& f : m.faces) {
    if (!f.bottom) continue;
    Eigen::Vector2d lo = f.polygon.polygon.outer.front(), hi = lo;
    for (const auto& q : f.polygon.polygon.outer) {
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
    for (double x = lo.x() + 0.005; x < hi.x(); x += 0.01) {
      for (double y = lo.y() + 0.005; y < hi.y(); y += 0.01) {
        const Eigen::Vector2d q(x, y);
        if (!brep::contains(f.polygon.polygon, q)) continue;
        if (nearestBorder(f.polygon.polygon, q).d2 <= params.inside_tol_m * params.inside_tol_m) continue;
        m.footprint.push_back(f.polygon.frame.toWorld(q));
      }
    }
  }
}

// Samples of face f on a grid of `step` (its centroid where the grid misses a narrow face), with the
// face's outward normal.
void sampleFace(const ModelFace& f, double step, std::vector<Eigen::Vector3d>& points,
                std::vector<Eigen::Vector3d>& normals) {
  Eigen::Vector2d lo = f.polygon.polygon.outer.front(), hi = lo;
  for (const auto& q : f.polygon.polygon.outer) {
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  const std::size_t before = points.size();
  for (double x = lo.x() + 0.5 * step; x < hi.x(); x += step) {
    for (double y = lo.y() + 0.5 * step; y < hi.y(); y += step) {
      if (!brep::contains(f.polygon.polygon, {x, y})) continue;
      points.push_back(f.polygon.frame.toWorld({x, y}));
      normals.push_back(f.plane.normal);
    }
  }
  if (points.size() == before) {
    points.push_back(f.centroid);
    normals.push_back(f.plane.normal);
  }
}

// Every non-bottom face on a grid of at least 8 mm (about 60 samples on a large face).
void indexSurface(Model& m) {
  for (const auto& f : m.faces) {
    if (!f.bottom) sampleFace(f, std::max(0.008, std::sqrt(f.area_m2 / 60.0)), m.surface_points, m.surface_normals);
  }
}

// A curved body that is no surface of revolution: the axis through its smooth faces' centroids
// (area-weighted), and samples on a 4 mm grid of what lies beyond the body's radius about it (a
// mug's handle), which alone decide its turn.
void indexSpin(Model& m) {
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  double area = 0.0;
  for (const auto& f : m.faces) {
    if (f.smooth.empty()) continue;
    axis += f.area_m2 * f.centroid;
    area += f.area_m2;
  }
  if (area <= 0.0 || revolutionAxis(m.symmetries)) return;
  const Eigen::Vector2d centre = axis.head<2>() / area;
  m.spin_point = Eigen::Vector3d(centre.x(), centre.y(), 0.0);
  double body_m = 0.0;
  for (const auto& f : m.faces) {
    if (f.smooth.empty()) continue;
    for (const auto& v : f.outer) body_m = std::max(body_m, (v.head<2>() - centre).norm());
  }
  constexpr double kBeyond_m = 0.002, kStep_m = 0.004;
  for (const auto& f : m.faces) {
    if (f.bottom) continue;
    std::vector<Eigen::Vector3d> points, normals;
    sampleFace(f, kStep_m, points, normals);
    for (std::size_t k = 0; k < points.size(); ++k) {
      if ((points[k].head<2>() - centre).norm() < body_m + kBeyond_m) continue;
      m.turn_points.push_back(points[k]);
      m.turn_normals.push_back(normals[k]);
    }
  }
}

}  // namespace

Model indexModel(const brep::ObjectModel& model, const RecognizerParams& params) {
  Model m;
  m.model = &model;
  const brep::BRep& b = model.brep;
  for (const auto& v : b.vertices()) {
    m.vertices.push_back(v.position);
    m.reference += v.position;
    m.box.extend(v.position);
    if (std::abs(v.position.z()) < 1e-6) m.bottom_points.push_back(v.position);
  }
  m.reference /= static_cast<double>(std::max<std::size_t>(m.vertices.size(), 1));
  for (const auto& v : m.vertices) m.radius_m = std::max(m.radius_m, (v - m.reference).norm());
  m.symmetries = symmetryGroup(b);
  m.mesh = brep::triangulate(b);
  indexFaces(m);
  indexSmooth(m, params);
  indexPairs(m, params);
  indexTopEdges(m);
  indexFootprint(m, params);
  indexSurface(m);
  indexSpin(m);
  return m;
}

}  // namespace facet::recog::detail
