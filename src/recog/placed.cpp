// A model placed in the scene: which scene faces it explains, the refinement of its pose over them,
// and the checks that accept or reject it.
#include "recog/internal.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace facet::recog::detail {
namespace {

// The 2D box of a polygon's outer ring, grown by `margin`, holds q.
bool nearBox(const brep::Polygon2& polygon, const Eigen::Vector2d& q, double margin) {
  Eigen::Vector2d lo = polygon.outer.front(), hi = lo;
  for (const auto& p : polygon.outer) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return (q.array() >= lo.array() - margin).all() && (q.array() <= hi.array() + margin).all();
}

// A scene face's loops in a model face's plane frame (model frame → plane), outer counter-clockwise.
brep::Polygon2 projected(const SceneFace& s, const brep::PlaneFrame& frame, const Eigen::Isometry3d& T_model_world) {
  brep::Polygon2 p;
  for (const auto& x : s.outer) p.outer.push_back(frame.toPlane(T_model_world * x));
  for (const auto& h : s.holes) {
    brep::Ring2 ring;
    for (const auto& x : h) ring.push_back(frame.toPlane(T_model_world * x));
    p.holes.push_back(std::move(ring));
  }
  if (brep::signedArea(p.outer) < 0) {
    std::reverse(p.outer.begin(), p.outer.end());
    for (auto& h : p.holes) std::reverse(h.begin(), h.end());
  }
  return p;
}

// Ray parity along a fixed skew direction against the model's triangles (model frame).
bool insideSolid(const Model& m, const Eigen::Vector3d& x) {
  const Eigen::Vector3d dir = Eigen::Vector3d(0.5773, 0.6012, 0.5526).normalized();
  int crossings = 0;
  const auto& pos = m.mesh.positions;
  for (std::size_t t = 0; t + 2 < m.mesh.indices.size(); t += 3) {
    const Eigen::Vector3d a = pos[m.mesh.indices[t]].cast<double>(), b = pos[m.mesh.indices[t + 1]].cast<double>(),
                          c = pos[m.mesh.indices[t + 2]].cast<double>();
    // Möller–Trumbore.
    const Eigen::Vector3d e1 = b - a, e2 = c - a, h = dir.cross(e2);
    const double det = e1.dot(h);
    if (std::abs(det) < 1e-15) continue;
    const Eigen::Vector3d s = x - a;
    const double u = s.dot(h) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = dir.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    if (e2.dot(q) / det > 0) ++crossings;
  }
  return (crossings & 1) != 0;
}

// Depth of a point inside the solid, bounded below by the nearest face plane.
double depthInside(const Model& m, const Eigen::Vector3d& x) {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& f : m.faces) d = std::min(d, -f.plane.signedDistance(x));
  return d;
}

// One residual into the normal equations (upper triangle of A only; refine mirrors it).
inline void accumulate(Eigen::Matrix<double, 6, 6>& A, Eigen::Matrix<double, 6, 1>& b, const Eigen::Vector3d& jw,
                       const Eigen::Vector3d& jt, double r, double w) {
  const double J[6] = {jw.x(), jw.y(), jw.z(), jt.x(), jt.y(), jt.z()};
  for (int i = 0; i < 6; ++i) {
    const double wi = w * J[i];
    for (int k = i; k < 6; ++k) A(i, k) += wi * J[k];
    b(i) -= wi * r;
  }
}

// Weight of a border pull near a model corner. The reconstruction rounds a corner (and mixed pixels
// spike out of it) over a length that grows with how sharply the border turns there: `reach` times
// the sine of the turn, `reach` for a right angle or sharper. Within it, which of the two edges is
// nearest says little, so the pull falls linearly to nothing at the corner.
double cornerFall(const BorderHit& hit, const ModelFace& f, double reach) {
  if (hit.ring < 0) return 1.0;
  const auto k = static_cast<std::size_t>(hit.ring);
  const brep::Ring2& r = k == 0 ? f.polygon.polygon.outer : f.polygon.polygon.holes[k - 1];
  const std::size_t n = r.size(), j = (hit.edge + n - 1) % n;
  const double to_end = (r[hit.edge] - r[j]).norm() * std::min(hit.t, 1.0 - hit.t);
  const double rounded = reach * f.turn_sin[k][hit.t < 0.5 ? j : hit.edge];
  return to_end < rounded ? to_end / rounded : 1.0;
}

}  // namespace

BorderHit nearestBorder(const brep::Polygon2& polygon, const Eigen::Vector2d& q) {
  BorderHit hit{q};
  const auto ring = [&](const brep::Ring2& r, int index) {
    for (std::size_t i = 0, j = r.size() - 1; i < r.size(); j = i++) {
      const Eigen::Vector2d &a = r[j], &b = r[i];
      if ((a.y() > q.y()) != (b.y() > q.y()) && q.x() < (b.x() - a.x()) * (q.y() - a.y()) / (b.y() - a.y()) + a.x())
        hit.inside = !hit.inside;
      // The squared distance without a division where q lies beyond either end (most edges).
      const Eigen::Vector2d ab = b - a, aq = q - a;
      const double along = aq.dot(ab), len2 = ab.squaredNorm();
      const bool before = along <= 0.0 || len2 <= 0.0, after = !before && along >= len2;
      const double d2 = before  ? aq.squaredNorm()
                        : after ? (q - b).squaredNorm()
                                : std::max(0.0, aq.squaredNorm() - along * along / len2);
      if (d2 < hit.d2) {
        const double t = before ? 0.0 : after ? 1.0 : along / len2;
        hit.d2 = d2;
        hit.nearest = a + t * ab;
        hit.ring = index;
        hit.edge = i;
        hit.t = t;
      }
    }
  };
  ring(polygon.outer, 0);
  for (std::size_t k = 0; k < polygon.holes.size(); ++k) ring(polygon.holes[k], static_cast<int>(k) + 1);
  return hit;
}

bool TableRaster::at(const Eigen::Vector3d& p) const {
  if (measured.empty()) return false;
  const Eigen::Vector2d q = (frame.toPlane(p) - min) / cell_m;
  const int i = static_cast<int>(std::floor(q.x())), j = static_cast<int>(std::floor(q.y()));
  if (i < 0 || j < 0 || i >= width || j >= height) return false;
  return measured[static_cast<std::size_t>(j) * static_cast<std::size_t>(width) + static_cast<std::size_t>(i)] != 0;
}

bool upright(const Eigen::Isometry3d& T, const brep::Plane& table, double angle_rad) {
  return T.linear().col(2).dot(table.normal) >= std::cos(angle_rad);
}

void associate(Candidate& c, const Scene& scene, const RecognizerParams& params, bool loose,
               const std::vector<char>* claimed) {
  const Model& m = *c.model;
  c.matches.clear();
  c.quick_area_m2 = 0.0;
  c.faces = 0;
  const double cos_max = std::cos((loose ? 2.0 : 1.0) * params.normal_angle_max_rad);
  const double dist_max = (loose ? 3.0 : 1.5) * params.plane_distance_max_m;
  const double margin = loose ? 0.02 : 0.005;
  const Eigen::Isometry3d T_model_world = c.T.inverse();
  const Eigen::Vector3d ref = c.T * m.reference;
  std::vector<double> area(m.faces.size(), 0.0);
  for (std::size_t j = 0; j < scene.faces.size(); ++j) {
    const SceneFace& s = scene.faces[j];
    if (s.table || (claimed != nullptr && (*claimed)[j])) continue;
    if ((s.centroid - ref).norm() > m.radius_m + s.radius_m + margin) continue;
    const Eigen::Vector3d n_model = T_model_world.linear() * s.plane.normal;
    const Eigen::Vector3d c_model = T_model_world * s.centroid;
    int best = -1;
    double best_d = dist_max;
    for (std::size_t i = 0; i < m.faces.size(); ++i) {
      const ModelFace& f = m.faces[i];
      if (f.bottom || f.plane.normal.dot(n_model) < cos_max) continue;
      const double d = std::abs(f.plane.signedDistance(c_model));
      if (d > best_d) continue;
      const Eigen::Vector2d q = f.polygon.frame.toPlane(c_model);
      if (!brep::contains(f.polygon.polygon, q) && !nearBox(f.polygon.polygon, q, margin)) continue;
      best = static_cast<int>(i);
      best_d = d;
    }
    if (best < 0) continue;
    c.matches.push_back({best, static_cast<int>(j)});
    area[static_cast<std::size_t>(best)] += s.area_m2;
  }
  for (std::size_t i = 0; i < m.faces.size(); ++i) {
    if (area[i] <= 0) continue;
    c.quick_area_m2 += std::min(area[i], m.faces[i].span_area_m2);
    ++c.faces;
  }
  if (scene.table && upright(c.T, *scene.table, params.normal_angle_max_rad)) ++c.faces;
}

void refine(Candidate& c, const Scene& scene, const RecognizerParams& params, const std::vector<char>* claimed,
            int first, int last) {
  const Model& m = *c.model;
  for (int iter = first; iter < last; ++iter) {
    associate(c, scene, params, iter < 3, claimed);
    if (c.matches.empty()) return;
    Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    const Eigen::Isometry3d T_model_world = c.T.inverse();
    for (const Match& mt : c.matches) {
      const ModelFace& f = m.faces[static_cast<std::size_t>(mt.model_face)];
      const SceneFace& s = scene.faces[static_cast<std::size_t>(mt.scene_face)];
      const Eigen::Vector3d n = c.T.linear() * f.plane.normal;
      const double d = f.plane.offset_m + n.dot(c.T.translation());
      // A scene face whose normal lies between two model faces (merged narrow facets) says little
      // about the rotation: its weight falls with the angle to its model face.
      const double a = std::acos(std::clamp(n.dot(s.plane.normal), -1.0, 1.0)) / (2.0 * std::numbers::pi / 180.0);
      // From a rough seed (the loose iterations) every other point does: they steer, the rest settle.
      const std::size_t stride = iter < 2 ? 2 : 1;
      const double w = static_cast<double>(stride) * s.area_m2 /
                       static_cast<double>(std::max<std::size_t>(s.points.size(), 1)) / (1.0 + a * a);
      for (std::size_t k = 0; k < s.points.size(); k += stride) {
        const Eigen::Vector3d& p = s.points[k];
        accumulate(A, b, n.cross(p), -n, n.dot(p) - d, w);
        // Where the view lost the face (an occluding object, the image's edge), its border is no edge.
        if (!s.cut.empty() && s.cut[k] != 0) continue;
        // Near its model face's border, a point pulls the border to `boundary_inset_m` outside it
        // (reconstructed borders lie that far inside the true ones); a point outside pulls harder.
        // The pull of a point inside falls with its depth there (deeper in, it is more likely an
        // occlusion border than the object's edge), and towards a sharp model corner (cornerFall).
        const Eigen::Vector3d x = T_model_world * p;
        const Eigen::Vector2d q = f.polygon.frame.toPlane(x);
        const BorderHit hit = nearestBorder(f.polygon.polygon, q);
        const bool inside = hit.inside;
        const Eigen::Vector2d qn = hit.nearest;
        const double dist = std::sqrt(hit.d2);
        if (dist < 1e-6 || (inside && dist > params.border_reach_m)) continue;
        // Across a smooth edge the surface goes on (a patch over several facets): no border there.
        if (hit.ring >= 0 && !f.smooth.empty() && f.smooth_edge[static_cast<std::size_t>(hit.ring)][hit.edge]) continue;
        const Eigen::Vector2d o2 = inside ? Eigen::Vector2d((qn - q) / dist) : Eigen::Vector2d((q - qn) / dist);
        const double r = (inside ? -dist : dist) + params.boundary_inset_m;
        const Eigen::Vector3d Q = c.T * f.polygon.frame.toWorld(qn);
        const Eigen::Vector3d o = c.T.linear() * (o2.x() * f.polygon.frame.u + o2.y() * f.polygon.frame.v);
        // From a rough seed a point far off pulls (less, beyond 3 cm); once the pose has settled, a
        // point outside by more than twice the border a reconstruction loses is more likely a face
        // grown over its edge (merged views, a neighbour at the same height) than the object's edge,
        // and its pull falls with the square of how far (a Cauchy-like weight).
        const double ar = std::abs(r), far = 2.0 * params.boundary_inset_m;
        double wr = iter >= 3 && ar > far ? w * (far / ar) * (far / ar) : ar > 0.03 ? w * 0.03 / ar : w;
        wr *= cornerFall(hit, f, params.border_reach_m);
        if (wr <= 0) continue;
        accumulate(A, b, -Q.cross(o), -o, r, inside ? 0.5 * wr * (1.0 - dist / params.border_reach_m) : wr);
      }
    }
    if (scene.table && upright(c.T, *scene.table, 3.0 * params.normal_angle_max_rad) && !m.bottom_points.empty()) {
      const Eigen::Vector3d u = scene.table->normal;
      const double w = 2.0 * m.visible_area_m2 / static_cast<double>(m.bottom_points.size());
      for (const auto& v : m.bottom_points) {
        const Eigen::Vector3d p = c.T * v;
        accumulate(A, b, p.cross(u), u, scene.table->signedDistance(p), w);
      }
    }
    A.triangularView<Eigen::StrictlyLower>() = A.transpose();
    // Levenberg-style damping keeps a direction no face constrains where it is; steps are capped.
    A.diagonal().array() += 1e-4 * (A.trace() / 6.0) + 1e-12;
    const Eigen::Matrix<double, 6, 1> x = A.ldlt().solve(b);
    if (!x.allFinite()) return;
    Eigen::Vector3d w = x.head<3>(), dt = x.tail<3>();
    if (w.norm() > 0.1) w *= 0.1 / w.norm();
    if (dt.norm() > 0.02) dt *= 0.02 / dt.norm();
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    if (w.norm() > 0) R = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R * c.T.linear();
    T.translation() = R * c.T.translation() + dt;
    c.T = T;
    if (w.norm() < kSettledRotation_rad && dt.norm() < kSettledTranslation_m) break;
  }
  if (scene.table) c.T = mostUpright(m, c.T, *scene.table);
  associate(c, scene, params, false, claimed);
}

Eigen::Isometry3d mostUpright(const Model& m, const Eigen::Isometry3d& T, const brep::Plane& table) {
  Eigen::Isometry3d best = T;
  for (const auto& S : m.symmetries) {
    const Eigen::Isometry3d TS = T * S;
    if (TS.linear().col(2).dot(table.normal) > best.linear().col(2).dot(table.normal) + 1e-9) best = TS;
  }
  return best;
}

int pointsInside(const Model& a, const Eigen::Isometry3d& T_world_a, const std::vector<Eigen::Vector3d>& world_points,
                 double tol) {
  const Eigen::Isometry3d T = T_world_a.inverse();
  Eigen::AlignedBox3d box = a.box;
  box.min().array() += tol;
  box.max().array() -= tol;
  int n = 0;
  for (const auto& p : world_points) {
    const Eigen::Vector3d x = T * p;
    if (!box.contains(x)) continue;
    if (insideSolid(a, x) && depthInside(a, x) > tol) ++n;
  }
  return n;
}

namespace {

// Sinking into the table or floating above it; on_table when upright and resting on it.
bool tableOk(Candidate& c, const Scene& scene, const RecognizerParams& params) {
  if (!scene.table) return true;
  double lowest = std::numeric_limits<double>::infinity();
  for (const auto& v : c.model->vertices) lowest = std::min(lowest, scene.table->signedDistance(c.T * v));
  if (upright(c.T, *scene.table, params.normal_angle_max_rad)) {
    c.score.on_table = std::abs(lowest) <= params.table_tol_m;
    return c.score.on_table;
  }
  return lowest >= -params.table_tol_m && lowest <= 2.0 * params.table_tol_m;
}

// Distance of a point (model frame) from the model's surface.
double surfaceDistance(const Model& m, const Eigen::Vector3d& x) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& f : m.faces) {
    const double dp = f.plane.signedDistance(x);
    if (std::abs(dp) >= best) continue;
    const BorderHit hit = nearestBorder(f.polygon.polygon, f.polygon.frame.toPlane(x));
    const double din = hit.inside ? 0.0 : std::sqrt(hit.d2);
    best = std::min(best, std::hypot(dp, din));
  }
  return best;
}

// Share of a scene face's samples (or border points) farther than tol from the placed surface.
double offSurface(const Model& m, const Eigen::Isometry3d& T_model_world, const SceneFace& s, double tol) {
  const auto& pts = s.samples.empty() ? s.points : s.samples;
  int off = 0;
  for (const auto& p : pts) off += surfaceDistance(m, T_model_world * p) > tol ? 1 : 0;
  return pts.empty() ? 0.0 : static_cast<double>(off) / static_cast<double>(pts.size());
}

// Coverage from polygon intersections; false when an explained scene face reaches well off the
// placed model's surface (beyond its own face is fine where a neighbouring face goes on: a
// reconstruction merges the narrow facets of a many-sided prism).
bool coverage(Candidate& c, const Scene& scene, const RecognizerParams& params) {
  const Model& m = *c.model;
  const Eigen::Isometry3d T_model_world = c.T.inverse();
  // Per model face, the scene area on it as measured and grown back by the border the
  // reconstruction lost (boundary_inset_m): coverage reads the grown area, the set's weight the
  // measured one (where two models explain the same faces, what was measured decides).
  std::vector<double> measured(m.faces.size(), 0.0), grown(m.faces.size(), 0.0);
  double sq = 0.0;
  std::size_t points = 0;
  c.explained.clear();
  for (const Match& mt : c.matches) {
    const ModelFace& f = m.faces[static_cast<std::size_t>(mt.model_face)];
    const SceneFace& s = scene.faces[static_cast<std::size_t>(mt.scene_face)];
    const brep::Polygon2 sp = projected(s, f.polygon.frame, T_model_world);
    const double off = offSurface(m, T_model_world, s, params.boundary_inset_m + 0.5 * params.plane_distance_max_m);
    if (off > params.max_outside && off * s.area_m2 > 5e-4) return false;
    // On a tessellated curved surface the patch explains the facets it runs over, not its own alone.
    auto add = [&](std::size_t i, const brep::Polygon2& on) {
      const brep::Polygon2& fp = m.faces[i].polygon.polygon;
      measured[i] += brep::intersectionArea(fp, on);
      for (const auto& g : brep::grow(on, params.boundary_inset_m)) grown[i] += brep::intersectionArea(fp, g);
    };
    add(static_cast<std::size_t>(mt.model_face), sp);
    for (const int j : f.smooth) {
      const auto k = static_cast<std::size_t>(j);
      add(k, projected(s, m.faces[k].polygon.frame, T_model_world));
    }
    if (off <= 0.5) c.explained.push_back(s.id);
    const Eigen::Vector3d n = c.T.linear() * f.plane.normal;
    const double d = f.plane.offset_m + n.dot(c.T.translation());
    for (const auto& p : s.points) sq += (n.dot(p) - d) * (n.dot(p) - d);
    points += s.points.size();
  }
  // Any other scene face near the model that lies partly on its surface must not go on well off it
  // (a box's top read as a frame's top would run on over the frame's hole).
  const Eigen::Vector3d ref = c.T * m.reference;
  const double tol = params.boundary_inset_m + 0.5 * params.plane_distance_max_m;
  for (const SceneFace& s : scene.faces) {
    if (s.table || (s.centroid - ref).norm() > m.radius_m + s.radius_m) continue;
    if (std::any_of(c.matches.begin(), c.matches.end(),
                    [&](const Match& mt) { return &scene.faces[static_cast<std::size_t>(mt.scene_face)] == &s; }))
      continue;
    const double off = offSurface(m, T_model_world, s, tol);
    if (off < 1.0 - params.max_outside && off > params.max_outside && off * s.area_m2 > 5e-4) return false;
  }
  c.score.explained_area_m2 = 0.0;
  c.score.explained_model_faces = 0;
  double covered = 0.0;
  for (std::size_t i = 0; i < m.faces.size(); ++i) {
    const double e = std::min(grown[i], m.faces[i].area_m2);
    covered += e;
    c.score.explained_area_m2 += std::min(measured[i], m.faces[i].area_m2);
    if (e >= 0.2 * m.faces[i].area_m2) ++c.score.explained_model_faces;
  }
  c.score.coverage = m.visible_area_m2 > 0 ? covered / m.visible_area_m2 : 0.0;
  c.score.rms_m = points > 0 ? std::sqrt(sq / static_cast<double>(points)) : 0.0;
  std::sort(c.explained.begin(), c.explained.end());
  return true;
}

// Scene area inside the placed solid, and measured table inside its footprint.
double violation(const Candidate& c, const Scene& scene, const RecognizerParams& params) {
  const Model& m = *c.model;
  double area = 0.0;
  const Eigen::Vector3d ref = c.T * m.reference;
  for (const SceneFace& s : scene.faces) {
    if (s.table || s.samples.empty() || (s.centroid - ref).norm() > m.radius_m + s.radius_m) continue;
    if (std::binary_search(c.explained.begin(), c.explained.end(), s.id)) continue;
    const int n = pointsInside(m, c.T, s.samples, params.inside_tol_m);
    area += s.area_m2 * n / static_cast<double>(s.samples.size());
  }
  if (!m.footprint.empty() && !scene.table_raster.measured.empty()) {
    int seen = 0;
    for (const auto& x : m.footprint) seen += scene.table_raster.at(c.T * x) ? 1 : 0;
    double bottom_area = 0.0;
    for (const auto& f : m.faces) bottom_area += f.bottom ? f.area_m2 : 0.0;
    area += bottom_area * seen / static_cast<double>(m.footprint.size());
  }
  return m.visible_area_m2 > 0 ? area / m.visible_area_m2 : 0.0;
}

// Calls f(pixel, z) for each of the placed model's samples (model frame, with their outward normals)
// that faces the camera, not beyond see_through_incidence_max_rad, and falls on the camera's
// width × height grid at camera depth z.
template <typename F>
void forFacingSamples(const Candidate& c, const std::vector<Eigen::Vector3d>& points,
                      const std::vector<Eigen::Vector3d>& normals, const RecognizerParams& params,
                      const ViewEvidence& view, int width, int height, F&& f) {
  const sensor::PinholeCamera& cam = view.camera;
  const Eigen::Isometry3d T_cam_model = view.T_world_cam.inverse() * c.T;
  const Eigen::Vector3d eye_model = c.T.inverse() * view.T_world_cam.translation();
  const double cos_oblique = std::cos(params.see_through_incidence_max_rad);
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Eigen::Vector3d& x = points[k];
    const Eigen::Vector3d to_eye = eye_model - x;
    if (normals[k].dot(to_eye) <= cos_oblique * to_eye.norm()) continue;
    const Eigen::Vector3d p = T_cam_model * x;
    if (p.z() <= 1e-3) continue;
    const long i = std::lround(cam.fx * p.x() / p.z() + cam.cx), j = std::lround(cam.fy * p.y() / p.z() + cam.cy);
    if (i < 0 || j < 0 || i >= width || j >= height) continue;
    f(static_cast<std::size_t>(j) * static_cast<std::size_t>(width) + static_cast<std::size_t>(i), p.z());
  }
}

}  // namespace

// The placed model's surface samples that face the camera, not beyond see_through_incidence_max_rad,
// looked up in φ(C): of those where the view measured a surface not in front of them, the share
// where it lies clearly behind them (seen through: the view measured free space where the model
// would be). Points rather than a render: a few hundred lookups cost microseconds where a render on
// lavapipe costs milliseconds, and a surface behind the model's own front is never behind the
// measured depth.
double seeThrough(Candidate& c, const RecognizerParams& params, const ViewEvidence& view) {
  const scene::Projection& cur = *view.current;
  if (cur.width != view.camera.width || cur.height != view.camera.height) return -1.0;
  // A curved body that is no surface of revolution is looked up in the measured depth where it is at
  // hand: the reconstruction leaves no face of a mug's handle, and φ(C) shows the table behind it.
  const bool measured = c.model->spin_point && withDepth(&view);
  std::size_t support = 0, through = 0;
  const Model& m = *c.model;
  forFacingSamples(c, m.surface_points, m.surface_normals, params, view, cur.width, cur.height,
                   [&](std::size_t px, double z) {
                     if (!measured && cur.face_id[px] == brep::kNoFace) return;
                     const double d = (measured ? view.measured_depth[px] : cur.depth_m[px]) - z;
                     if (!std::isfinite(d)) return;
                     if (d > params.see_through_tol_m)
                       ++through;
                     else if (d > -params.see_through_tol_m)
                       ++support;
                   });
  c.score.seen_samples = static_cast<int>(support);
  return support + through > 0 ? static_cast<double>(through) / static_cast<double>(support + through) : 0.0;
}

// depthSupport (internal.hpp): a sample the view measured something in front of (hidden) or nothing
// at counts neither way.
double depthSupport(const Candidate& c, const RecognizerParams& params, const ViewEvidence& view, double tol) {
  if (!withDepth(&view)) return 0.0;
  double support = 0.0;
  const Model& m = *c.model;
  forFacingSamples(c, m.turn_points, m.turn_normals, params, view, view.camera.width, view.camera.height,
                   [&](std::size_t px, double z) {
                     const double d = view.measured_depth[px] - z;
                     if (!std::isfinite(d) || d < -tol) return;
                     support += d <= tol ? 1.0 - (d / tol) * (d / tol) : -1.0;
                   });
  return support;
}

bool verify(Candidate& c, const Scene& scene, const RecognizerParams& params, const ViewEvidence* view,
            bool accepted_before) {
  c.blocker = false;
  c.score.seen_samples = 0;
  if (!tableOk(c, scene, params)) return false;
  if (!coverage(c, scene, params)) return false;
  // Resting on the table, the table is one of the planes that fix the pose; lying any other way,
  // the model needs a face more and more of its area explained.
  const int faces = c.score.explained_model_faces + (c.score.on_table ? 1 : 0);
  const int needed = params.min_faces + (c.score.on_table ? 0 : 1);
  if (faces < needed || c.score.explained_model_faces < 1 || c.score.rms_m > params.max_rms_m) return false;
  // Where the view confirms the placed model, less of it must be in the scene (min_coverage_seen).
  const double unseen_coverage = params.min_coverage + offTableCoverage(c);
  const double seen_coverage = lowestCoverage(params, view) + offTableCoverage(c);
  if (c.score.coverage < kBlockerShare * seen_coverage) return false;
  c.score.violation = violation(c, scene, params);
  if (c.score.violation > params.max_violation) return false;
  if (withView(view)) {
    c.score.see_through = seeThrough(c, params, *view);
    if (c.score.see_through > params.max_see_through) return false;
  }
  const bool confirmed = (accepted_before && withView(view)) ||
                         (c.score.seen_samples >= kSeenSamples && c.score.explained_model_faces >= 2);
  c.blocker = c.score.coverage < (confirmed ? seen_coverage : unseen_coverage);
  return !c.blocker;
}

}  // namespace facet::recog::detail
