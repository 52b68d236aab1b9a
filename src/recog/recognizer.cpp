// The search: the scene as the recogniser reads it, candidate poses from face pairs (and from one
// face on the table), refinement, verification and the greedy choice of a consistent set.
#include "recog/internal.hpp"

#include "facet/core/error.hpp"
#include "facet/core/fault.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace facet::recog {
namespace {

using detail::Candidate;
using detail::Model;
using detail::ModelFace;
using detail::Scene;
using detail::SceneFace;

int convexity(const SceneFace& a, const SceneFace& b) {
  return (a.plane.signedDistance(b.centroid) < 0 ? 1 : 0) | (b.plane.signedDistance(a.centroid) < 0 ? 2 : 0);
}

double gap(const SceneFace& a, const SceneFace& b) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& p : a.points) {
    for (const auto& q : b.points) best = std::min(best, (p - q).squaredNorm());
  }
  return std::sqrt(best);
}

// An extent-based translation along `l` for the rotated model faces against the scene faces.
std::vector<double> alongLine(const Eigen::Matrix3d& R, const std::vector<const ModelFace*>& model_faces,
                              const std::vector<const SceneFace*>& scene_faces, const Eigen::Vector3d& l) {
  double s_lo = std::numeric_limits<double>::infinity(), s_hi = -s_lo, m_lo = s_lo, m_hi = -s_lo;
  for (const auto* s : scene_faces) {
    for (const auto& p : s->outer) {
      s_lo = std::min(s_lo, l.dot(p));
      s_hi = std::max(s_hi, l.dot(p));
    }
  }
  for (const auto* f : model_faces) {
    for (const auto& p : f->outer) {
      m_lo = std::min(m_lo, l.dot(R * p));
      m_hi = std::max(m_hi, l.dot(R * p));
    }
  }
  const double a = s_lo - m_lo, b = s_hi - m_hi;
  if (std::abs(a - b) < 0.005) return {0.5 * (a + b)};
  return {a, b};
}

// The translations for rotation R that put model planes through scene points, plus a third row.
Eigen::Vector3d solveTranslation(const Eigen::Matrix3d& rows, const Eigen::Vector3d& rhs) {
  return rows.fullPivLu().solve(rhs);
}

// Whether two placed models overlap in space by more than the tolerance.
bool collide(const Candidate& a, const Candidate& b, double tol) {
  const double d = (a.T * a.model->reference - b.T * b.model->reference).norm();
  if (d > a.model->radius_m + b.model->radius_m) return false;
  // Vertices and surface samples: two solids can interpenetrate with no vertex of either inside the other.
  auto placed = [](const Candidate& c) {
    std::vector<Eigen::Vector3d> out;
    for (const auto& v : c.model->vertices) out.push_back(c.T * v);
    for (const auto& v : c.model->surface_points) out.push_back(c.T * v);
    out.push_back(c.T * c.model->reference);
    return out;
  };
  return detail::pointsInside(*a.model, a.T, placed(b), tol) > 0 ||
         detail::pointsInside(*b.model, b.T, placed(a), tol) > 0;
}

class Search {
 public:
  static constexpr int kRivals = 3;  // verified hypotheses kept per scene region
  // Verification needs min_coverage of the model explained; a candidate whose matched area after the
  // loose iterations is below this share of that is not refined on. In bench_recog's scenes every
  // verified candidate had at least 1.02 of it, and 59 % of those that failed less than 0.8.
  static constexpr double kOpenShare = 0.8;
  static constexpr std::size_t kExactGroup = 20;  // conflict groups solved exactly up to this size

  Search(const std::vector<Model>& models, const Scene& scene, const RecognizerParams& params,
         const std::vector<char>& claimed)
      : models_(models), scene_(scene), params_(params), claimed_(claimed) {}

  // Candidates from every seed, refined, then verified best first, keeping runners-up: a candidate
  // is verified unless kRivals verified ones already explain most of its faces, or it repeats a
  // verified pose. The verified ones then compete as a set (select), with `contenders`: kept
  // hypotheses, verified in this scene already, whose faces the seeds may use.
  std::vector<Candidate> run(const ViewEvidence* view, const std::vector<Candidate>& kept, std::vector<char>& claimed,
                             std::vector<Candidate> contenders = {}) {
    seedPairs();
    if (scene_.table) {
      seedTable();
      seedTops();
    }
    // Two loose iterations for every candidate give the order; the rest only for those still open.
    for (auto& c : candidates_) detail::refine(c, scene_, params_, &claimed_, 0, 2);
    std::sort(candidates_.begin(), candidates_.end(),
              [](const Candidate& x, const Candidate& y) { return x.quick_area_m2 > y.quick_area_m2; });
    dropRepeats();
    const double coverage = detail::lowestCoverage(params_, view);
    std::vector<Candidate> verified = std::move(contenders);
    for (auto& c : verified) c.weight = weight(c);
    for (auto& c : candidates_) {
      if (c.matches.empty() || c.quick_area_m2 < kOpenShare * coverage * c.model->visible_area_m2 ||
          rivals(c, verified) >= kRivals)
        continue;
      // One that only the view's confirmation could accept is refined on only where the view, at the
      // loose pose, already measured it and saw through it little (a few hundred lookups against
      // six Gauss-Newton iterations: on a grid of same-size boxes this halves the stage's time).
      if (detail::withView(view) && c.quick_area_m2 < kOpenShare * params_.min_coverage * c.model->visible_area_m2) {
        const double through = detail::seeThrough(c, params_, *view);
        if (c.score.seen_samples < kSeenSamples || through > 2.0 * params_.max_see_through) continue;
      }
      detail::refine(c, scene_, params_, &claimed_, 2, 8);
      if (c.matches.empty() || rivals(c, verified) >= kRivals || repeats(c, verified)) continue;
      const bool ok = detail::verify(c, scene_, params_, view);
      if (!(ok || c.blocker)) continue;
      if (c.model->spin_point) spin(c, view);
      if (!consistent(c, kept, claimed)) continue;
      c.weight = weight(c);
      verified.push_back(std::move(c));
    }
    markUndecided(verified);
    std::vector<Candidate> accepted = select(std::move(verified));
    for (auto& c : accepted) {
      polish(c, view);
      for (brep::FaceId id : c.explained) claimed[indexOf(id)] = 1;
    }
    return accepted;
  }

  // A chosen hypothesis refined on until its steps settle (kPolishIterations at most): the search's
  // six iterations order the candidates, but a pose that the border of one face alone fixes (a ring
  // seen from above, its walls hidden) converges slowly, each step about 0.8 of the last. The
  // refined pose replaces the chosen one where it verifies again and explains the same faces, so the
  // set stays as consistent as it was chosen.
  void polish(Candidate& c, const ViewEvidence* view) const {
    Candidate p = c;
    detail::refine(p, scene_, params_, &claimed_, 8, 8 + detail::kPolishIterations);
    if (c.model->spin_point) p.T = detail::keepTurn(*c.model, c.T, p.T);
    if (!detail::verify(p, scene_, params_, view, c.kept_id != 0) || p.explained != c.explained) return;
    p.weight = c.weight;
    c = std::move(p);
  }

  // Seeds that the first iterations brought to the same pose (1 cm, 6°) as a better one (candidates
  // are sorted by matched area): refining them on would repeat its work.
  void dropRepeats() {
    std::vector<Candidate> kept;
    kept.reserve(candidates_.size());
    for (auto& c : candidates_) {
      if (c.matches.empty()) continue;
      const Eigen::Vector3d ref = c.T * c.model->reference;
      const bool repeated = std::any_of(kept.begin(), kept.end(), [&](const Candidate& k) {
        return k.model == c.model && (k.T * c.model->reference - ref).norm() < 0.01 &&
               poseError(k.T, c.T, c.model->symmetries, c.model->reference).rotation_rad <
                   6.0 * std::numbers::pi / 180.0;
      });
      if (!repeated) kept.push_back(std::move(c));
    }
    candidates_ = std::move(kept);
  }

  // Two placements of one model that the scene does not decide between (detail::undecidedPoses).
  static bool undecidedPair(const Candidate& a, const Candidate& b) {
    return a.model == b.model && detail::undecidedPoses(*a.model, a.weight, a.T, b.weight, b.T);
  }

  // A pose the scene does not decide: another verified placement of the same model (undecidedPair)
  // explains at least half the same scene faces (a mug whose handle no view has seen). Both still
  // compete as blockers, so that no other model is named there, but neither is named.
  void markUndecided(std::vector<Candidate>& verified) const {
    std::vector<char> undecided(verified.size(), 0);
    for (std::size_t i = 0; i < verified.size(); ++i) {
      for (std::size_t j = i + 1; j < verified.size(); ++j) {
        const Candidate &a = verified[i], &b = verified[j];
        if (!undecidedPair(a, b)) continue;
        const auto shared = std::count_if(a.explained.begin(), a.explained.end(), [&](brep::FaceId id) {
          return std::binary_search(b.explained.begin(), b.explained.end(), id);
        });
        if (2 * static_cast<std::size_t>(shared) < std::min(a.explained.size(), b.explained.size())) continue;
        undecided[i] = undecided[j] = 1;
      }
    }
    for (std::size_t i = 0; i < verified.size(); ++i) verified[i].blocker = verified[i].blocker || undecided[i];
  }

  // A placement of a curved body that is no surface of revolution (a mug), turned about its axis in
  // kSpinSteps steps and refined from each; the turns that verify compete (detail::chooseTurn), and
  // the chosen one replaces c, at the angle the view's depth supports best where it still verifies
  // there. Where the view does not decide the turn (it saw no handle), c stays a blocker.
  void spin(Candidate& c, const ViewEvidence* view) const {
    const Model& m = *c.model;
    c.weight = weight(c);
    std::vector<Candidate> turns{c};
    const Eigen::Vector3d axis = c.T.linear().col(2), p = c.T * *m.spin_point;
    for (int k = 1; k < detail::kSpinSteps; ++k) {
      Candidate t;
      t.model = &m;
      t.T = detail::turned(c.T, p, axis, 2.0 * std::numbers::pi * k / detail::kSpinSteps);
      detail::refine(t, scene_, params_, &claimed_);
      if (t.matches.empty() || !(detail::verify(t, scene_, params_, view) || t.blocker)) continue;
      t.weight = weight(t);
      turns.push_back(std::move(t));
    }
    const detail::TurnChoice choice = detail::chooseTurn(turns, params_, view);
    Candidate chosen = std::move(turns[choice.best]);
    if (!choice.at.isApprox(chosen.T)) {
      Candidate fine = chosen;
      fine.T = choice.at;
      if (detail::verify(fine, scene_, params_, view) || fine.blocker) {
        fine.weight = weight(fine);
        chosen = std::move(fine);
      }
    }
    c = std::move(chosen);
    c.blocker = c.blocker || choice.undecided;
  }

  // Verified candidates whose explained faces hold more than half of c's matched area.
  int rivals(const Candidate& c, const std::vector<Candidate>& verified) const {
    int n = 0;
    for (const auto& v : verified) {
      if (v.blocker) continue;
      double area = 0.0;
      for (const auto& mt : c.matches) {
        const SceneFace& s = scene_.faces[static_cast<std::size_t>(mt.scene_face)];
        if (std::binary_search(v.explained.begin(), v.explained.end(), s.id)) area += s.area_m2;
      }
      n += area > 0.5 * c.quick_area_m2 ? 1 : 0;
    }
    return n;
  }

  // What a hypothesis adds to a set: the scene area it explains (as measured), less the model area on which the
  // scene contradicts it (scene surface inside the solid, measured free space where its surface
  // would be) and less hypothesis_cost_m2; a small share of its coverage breaks near ties towards
  // the model more of whose surface the view explains.
  double weight(const Candidate& c) const {
    const double contradicted = c.model->visible_area_m2 * (c.score.violation + std::max(0.0, c.score.see_through));
    return (c.score.explained_area_m2 - contradicted - params_.hypothesis_cost_m2) * (1.0 + 0.05 * c.score.coverage);
  }

  // The subset of pairwise consistent hypotheses (no scene face explained twice, no two solids in
  // the same space) of the largest total weight: exact by branch and bound within each connected
  // group of conflicts up to kExactGroup hypotheses, a greedy choice improved by single swaps beyond.
  // Best first.
  std::vector<Candidate> select(std::vector<Candidate> verified) const {
    const std::size_t n = verified.size();
    std::vector<std::vector<char>> conflict(n, std::vector<char>(n, 0));
    for (std::size_t a = 0; a < n; ++a) {
      for (std::size_t b = a + 1; b < n; ++b) {
        const bool c = sharesFace(verified[a], verified[b]) || collide(verified[a], verified[b], params_.inside_tol_m);
        conflict[a][b] = conflict[b][a] = c ? 1 : 0;
      }
    }
    std::vector<char> chosen(n, 0), seen(n, 0);
    for (std::size_t s = 0; s < n; ++s) {
      if (seen[s]) continue;
      std::vector<std::size_t> group{s};
      seen[s] = 1;
      for (std::size_t k = 0; k < group.size(); ++k) {
        for (std::size_t b = 0; b < n; ++b) {
          if (!seen[b] && conflict[group[k]][b]) {
            seen[b] = 1;
            group.push_back(b);
          }
        }
      }
      std::sort(group.begin(), group.end(),
                [&](std::size_t x, std::size_t y) { return verified[x].weight > verified[y].weight; });
      for (std::size_t k : detail::chooseIn(group, verified, conflict, kExactGroup)) chosen[k] = 1;
    }
    std::vector<Candidate> out;
    for (std::size_t k = 0; k < n; ++k) {
      if (chosen[k] && !verified[k].blocker && verified[k].weight > 0) out.push_back(std::move(verified[k]));
    }
    std::stable_sort(out.begin(), out.end(),
                     [](const Candidate& x, const Candidate& y) { return x.weight > y.weight; });
    return out;
  }

  static bool sharesFace(const Candidate& a, const Candidate& b) {
    for (brep::FaceId id : a.explained) {
      if (std::binary_search(b.explained.begin(), b.explained.end(), id)) return true;
    }
    return false;
  }

  std::size_t indexOf(brep::FaceId id) const {
    for (std::size_t j = 0; j < scene_.faces.size(); ++j) {
      if (scene_.faces[j].id == id) return j;
    }
    return scene_.faces.size();
  }

  // Whether c explains no claimed scene face and collides with no kept solid.
  bool consistent(const Candidate& c, const std::vector<Candidate>& kept, const std::vector<char>& claimed) const {
    for (brep::FaceId id : c.explained) {
      if (claimed[indexOf(id)]) return false;
    }
    return std::none_of(kept.begin(), kept.end(),
                        [&](const Candidate& k) { return collide(c, k, params_.inside_tol_m); });
  }

  // The same model within 1 cm; for a curved body that spin() turns, its axis within 1 cm (spin
  // tried every turn there).
  static bool repeats(const Candidate& c, const std::vector<Candidate>& accepted) {
    const Eigen::Vector3d& at = c.model->spin_point ? *c.model->spin_point : c.model->reference;
    const Eigen::Vector3d ref = c.T * at;
    for (const auto& k : accepted) {
      if (k.model == c.model && (k.T * at - ref).norm() < 0.01) return true;
    }
    return false;
  }

 private:
  bool eligible(std::size_t j) const {
    const SceneFace& s = scene_.faces[j];
    return !s.table && !claimed_[j] && s.area_m2 >= params_.min_face_area_m2;
  }

  bool fits(const SceneFace& s, const ModelFace& f) const {
    return s.diameter_m <= f.diameter_m + 0.015 && s.area_m2 <= 1.2 * f.span_area_m2 + 5e-4;
  }

  // Keeps a rough candidate when it matches enough, and is not one already kept.
  void offer(const Model& m, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
    if (static_cast<int>(candidates_.size()) >= params_.max_candidates) return;
    Candidate c;
    c.model = &m;
    c.T.linear() = R;
    c.T.translation() = t;
    if (!t.allFinite()) return;
    if (scene_.table) {
      double lowest = std::numeric_limits<double>::infinity();
      for (const auto& v : m.vertices) lowest = std::min(lowest, scene_.table->signedDistance(c.T * v));
      if (lowest < -0.02 || lowest > 0.03) return;
    }
    detail::associate(c, scene_, params_, true, &claimed_);
    if (c.faces < params_.min_faces || c.quick_area_m2 < 0.5 * params_.min_coverage * m.visible_area_m2) return;
    const Eigen::Vector3d ref = c.T * m.reference;
    for (const auto& k : candidates_) {
      if (k.model != &m || (k.T * m.reference - ref).norm() > 0.01) continue;
      if (poseError(k.T, c.T, m.symmetries, m.reference).rotation_rad < 6.0 * std::numbers::pi / 180.0) return;
    }
    candidates_.push_back(std::move(c));
  }

  // Two neighbouring non-parallel scene faces against every model pair of the same angle and edge.
  void seedPairs() {
    struct Pair {
      std::size_t a, b;
      double weight;
    };
    std::vector<Pair> pairs;
    for (std::size_t i = 0; i < scene_.faces.size(); ++i) {
      if (!eligible(i)) continue;
      for (std::size_t j = i + 1; j < scene_.faces.size(); ++j) {
        if (!eligible(j)) continue;
        const SceneFace &a = scene_.faces[i], &b = scene_.faces[j];
        const double angle = std::acos(std::clamp(a.plane.normal.dot(b.plane.normal), -1.0, 1.0));
        if (angle < params_.min_pair_angle_rad || angle > std::numbers::pi - params_.min_pair_angle_rad) continue;
        if ((a.centroid - b.centroid).norm() > a.radius_m + b.radius_m + params_.neighbour_gap_m) continue;
        if (gap(a, b) > params_.neighbour_gap_m) continue;
        pairs.push_back({i, j, std::min(a.area_m2, b.area_m2)});
      }
    }
    std::sort(pairs.begin(), pairs.end(), [](const Pair& x, const Pair& y) { return x.weight > y.weight; });
    for (const Pair& p : pairs) {
      seedPair(scene_.faces[p.a], scene_.faces[p.b]);
      seedPair(scene_.faces[p.b], scene_.faces[p.a]);
    }
  }

  void seedPair(const SceneFace& sa, const SceneFace& sb) {
    const double angle = std::acos(std::clamp(sa.plane.normal.dot(sb.plane.normal), -1.0, 1.0));
    const int conv = convexity(sa, sb);
    for (const Model& m : models_) {
      for (const auto& mp : m.pairs) {
        if (mp.convexity != conv || std::abs(mp.angle - angle) > 2.0 * params_.normal_angle_max_rad) continue;
        const ModelFace &fa = m.faces[static_cast<std::size_t>(mp.a)], &fb = m.faces[static_cast<std::size_t>(mp.b)];
        if (!fits(sa, fa) || !fits(sb, fb)) continue;
        const Eigen::Matrix3d R =
            detail::frameRotation(fa.plane.normal, fb.plane.normal, sa.plane.normal, sb.plane.normal);
        placeFromPlanes(m, R, {&fa, &fb}, {&sa, &sb});
      }
    }
  }

  // Translation from the planes of matched faces; the third direction from the table or extents.
  void placeFromPlanes(const Model& m, const Eigen::Matrix3d& R, const std::vector<const ModelFace*>& mf,
                       const std::vector<const SceneFace*>& sf) {
    Eigen::Matrix3d rows;
    Eigen::Vector3d rhs;
    for (int k = 0; k < 2; ++k) {
      const Eigen::Vector3d r = R * mf[static_cast<std::size_t>(k)]->plane.normal;
      rows.row(k) = r.transpose();
      rhs(k) = r.dot(sf[static_cast<std::size_t>(k)]->centroid) - mf[static_cast<std::size_t>(k)]->plane.offset_m;
    }
    const Eigen::Vector3d l = rows.row(0).transpose().cross(rows.row(1).transpose()).normalized();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R;
    if (scene_.table && upright(R) && std::abs(l.dot(scene_.table->normal)) > 0.5) {
      rows.row(2) = scene_.table->normal.transpose();
      rhs(2) = scene_.table->offset_m;
      offer(m, R, solveTranslation(rows, rhs));
      return;
    }
    std::vector<const ModelFace*> mf_real;
    std::vector<const SceneFace*> sf_real;
    for (std::size_t k = 0; k < sf.size(); ++k) {
      if (sf[k]->table) continue;
      mf_real.push_back(mf[k]);
      sf_real.push_back(sf[k]);
    }
    rows.row(2) = l.transpose();
    for (double t_l : alongLine(R, mf_real, sf_real, l)) {
      rhs(2) = t_l;
      offer(m, R, solveTranslation(rows, rhs));
    }
  }

  bool upright(const Eigen::Matrix3d& R) const {
    return R.col(2).dot(scene_.table->normal) >= std::cos(params_.normal_angle_max_rad);
  }

  // A vertical scene face on the table against every model side next to the bottom.
  void seedTable() {
    SceneFace table;
    table.plane = *scene_.table;
    table.centroid = scene_.table->offset_m * scene_.table->normal;
    table.table = true;
    for (std::size_t j = 0; j < scene_.faces.size(); ++j) {
      if (!eligible(j)) continue;
      const SceneFace& s = scene_.faces[j];
      if (std::abs(s.plane.normal.dot(scene_.table->normal)) > std::sin(params_.normal_angle_max_rad)) continue;
      double low = std::numeric_limits<double>::infinity();
      for (const auto& p : s.points) low = std::min(low, scene_.table->signedDistance(p));
      if (low > 0.03) continue;
      for (const Model& m : models_) {
        for (const auto& mp : m.pairs) {
          const ModelFace &fa = m.faces[static_cast<std::size_t>(mp.a)], &fb = m.faces[static_cast<std::size_t>(mp.b)];
          const ModelFace* side = fa.bottom ? &fb : fb.bottom ? &fa : nullptr;
          const ModelFace* bottom = fa.bottom ? &fa : &fb;
          if (side == nullptr || std::abs(side->plane.normal.z()) > 1e-6 || !fits(s, *side)) continue;
          const Eigen::Matrix3d R =
              detail::frameRotation(bottom->plane.normal, side->plane.normal, -scene_.table->normal, s.plane.normal);
          placeFromPlanes(m, R, {side, bottom}, {&s, &table});
        }
      }
    }
  }

  // One horizontal scene face at the height of a model's top face: yaw from its longest edges.
  void seedTops() {
    const Eigen::Vector3d u = scene_.table->normal;
    const Eigen::Matrix3d R_up = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), u).toRotationMatrix();
    for (std::size_t j = 0; j < scene_.faces.size(); ++j) {
      if (!eligible(j)) continue;
      const SceneFace& s = scene_.faces[j];
      if (s.plane.normal.dot(u) < std::cos(params_.normal_angle_max_rad)) continue;
      const double h = scene_.table->signedDistance(s.centroid);
      for (const auto& [p0, p1] : longestEdges(s)) {
        const Eigen::Vector3d ds = (p1 - p0).normalized();
        for (const Model& m : models_) {
          for (const auto& e : m.top_edges) {
            const ModelFace& f = m.faces[static_cast<std::size_t>(e.face)];
            if (std::abs(f.plane.offset_m - h) > 1.5 * params_.plane_distance_max_m || !fits(s, f)) continue;
            if ((p1 - p0).norm() > (e.p1 - e.p0).norm() + 0.015) continue;
            const Eigen::Vector3d dm = R_up * (e.p1 - e.p0).normalized();
            const double yaw = std::atan2(dm.cross(ds).dot(u), dm.dot(ds));
            const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, u).toRotationMatrix() * R_up;
            const Eigen::Vector3d perp = u.cross(ds);
            Eigen::Matrix3d rows;
            rows << u.transpose(), perp.transpose(), ds.transpose();
            const Eigen::Vector3d q0 = R * e.p0, q1 = R * e.p1;
            for (const double t_l : {ds.dot(p0) - ds.dot(q0), ds.dot(p1) - ds.dot(q1)}) {
              const Eigen::Vector3d rhs(scene_.table->offset_m, perp.dot(p0) - perp.dot(q0), t_l);
              offer(m, R, solveTranslation(rows, rhs));
            }
          }
        }
      }
    }
  }

  // The two longest straight runs of a face's outer loop (consecutive edges within 10°).
  static std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> longestEdges(const SceneFace& s) {
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> runs;
    const auto& o = s.outer;
    const std::size_t n = o.size();
    if (n < 3) return runs;
    std::size_t k = 0;
    while (k < n) {
      const Eigen::Vector3d start = o[k];
      Eigen::Vector3d dir = (o[(k + 1) % n] - start).normalized();
      std::size_t e = k + 1;
      while (e < n && (o[(e + 1) % n] - o[e % n]).normalized().dot(dir) > std::cos(10.0 * std::numbers::pi / 180.0))
        ++e;
      runs.emplace_back(start, o[e % n]);
      k = e;
    }
    std::sort(runs.begin(), runs.end(), [](const auto& x, const auto& y) {
      return (x.second - x.first).squaredNorm() > (y.second - y.first).squaredNorm();
    });
    if (runs.size() > 2) runs.resize(2);
    return runs;
  }

  const std::vector<Model>& models_;
  const Scene& scene_;
  const RecognizerParams& params_;
  const std::vector<char>& claimed_;
  std::vector<Candidate> candidates_;
};

Recognition toRecognition(const Candidate& c, std::uint32_t id, int views) {
  Recognition r;
  r.hypothesis.id = id;
  r.hypothesis.model = c.model->model->name;
  r.hypothesis.T_world_model = c.T;
  r.score = c.score;
  r.explained_faces = c.explained;
  r.views = views;
  return r;
}

void checkParams(const RecognizerParams& p) {
  const double values[] = {p.normal_angle_max_rad,
                           p.plane_distance_max_m,
                           p.neighbour_gap_m,
                           p.min_pair_angle_rad,
                           p.min_coverage,
                           p.min_coverage_seen,
                           p.compete_coverage,
                           p.min_face_area_m2,
                           p.max_outside,
                           p.boundary_inset_m,
                           p.border_reach_m,
                           p.inside_tol_m,
                           p.max_violation,
                           p.max_rms_m,
                           p.table_tol_m,
                           p.see_through_tol_m,
                           p.max_see_through,
                           p.hypothesis_cost_m2,
                           p.see_through_incidence_max_rad};
  for (double v : values) {
    if (!std::isfinite(v) || v < 0)
      throw Error("recognizer: a tolerance is negative or not finite", ErrorCode::kInvalidArgument);
  }
  if (p.min_faces < 1 || p.max_candidates < 1 || p.confirm_views < 1 || p.normal_angle_max_rad <= 0 ||
      p.plane_distance_max_m <= 0)
    throw Error(
        "recognizer: min_faces, max_candidates, confirm_views and the normal and plane tolerances must be "
        "positive",
        ErrorCode::kInvalidArgument);
}

// A model the recogniser can place: valid, and closed (every half-edge has its twin).
void checkModel(const brep::ObjectModel& m) {
  const auto violations = m.brep.validate();
  if (!violations.empty())
    throw Error(fmt::format("recognizer: model '{}' is not a valid B-Rep: {}", m.name, violations.front().message),
                ErrorCode::kInvalidModel);
  if (m.brep.faces().size() < 4)
    throw Error(fmt::format("recognizer: model '{}' has {} faces; a closed solid has at least 4", m.name,
                            m.brep.faces().size()),
                ErrorCode::kInvalidModel);
  for (std::size_t k = 0; k < m.brep.halfedges().size(); ++k) {
    if (m.brep.halfedges()[k].twin == brep::kInvalid)
      throw Error(fmt::format("recognizer: model '{}' is not closed: face {} has an edge no other face shares", m.name,
                              m.brep.faces()[static_cast<std::size_t>(m.brep.halfedges()[k].face)].id),
                  ErrorCode::kInvalidModel);
  }
}

}  // namespace

Recognizer::Recognizer(const brep::ObjectDatabase& database, RecognizerParams params)
    : index_(std::make_unique<Index>()), params_(params) {
  checkParams(params_);
  if (database.empty()) throw Error("recognizer: the object database is empty", ErrorCode::kInvalidArgument);
  for (const auto& m : database) checkModel(m);
  index_->database = database;
  for (const auto& m : index_->database) {
    index_->models.push_back(detail::indexModel(m, params_));
  }
}

Recognizer::~Recognizer() = default;
Recognizer::Recognizer(Recognizer&&) noexcept = default;
Recognizer& Recognizer::operator=(Recognizer&&) noexcept = default;

const brep::ObjectDatabase& Recognizer::database() const { return index_->database; }

const std::vector<Eigen::Isometry3d>& Recognizer::symmetries(const std::string& model) const {
  for (const auto& m : index_->models) {
    if (m.model->name == model) return m.symmetries;
  }
  throw Error(fmt::format("recognizer: no model '{}' in the index", model), ErrorCode::kInvalidArgument);
}

Eigen::Vector3d Recognizer::referencePoint(const std::string& model) const {
  for (const auto& m : index_->models) {
    if (m.model->name == model) return m.reference;
  }
  throw Error(fmt::format("recognizer: no model '{}' in the index", model), ErrorCode::kInvalidArgument);
}

std::vector<Recognition> Recognizer::recognize(const brep::BRep& scene, const std::optional<brep::Plane>& table,
                                               const ViewEvidence* view) const {
  if (fault::trip(fault::Site::kRecognition)) throw Error("recognizer: injected fault", ErrorCode::kInvalidArgument);
  const Scene s = detail::sceneOf(scene, params_.use_table ? table : std::nullopt, view);
  std::vector<char> claimed(s.faces.size(), 0);
  const std::vector<char> none(s.faces.size(), 0);
  const auto found = Search(index_->models, s, params_, none).run(view, {}, claimed);
  std::vector<Recognition> out;
  for (const auto& c : found) out.push_back(toRecognition(c, static_cast<std::uint32_t>(out.size() + 1), 1));
  return out;
}

std::vector<Recognition> Recognizer::follow(const std::vector<Recognition>& previous, std::uint32_t& next_id,
                                            const brep::BRep& scene, const std::optional<brep::Plane>& table,
                                            const ViewEvidence* view) const {
  if (fault::trip(fault::Site::kRecognition)) throw Error("recognizer: injected fault", ErrorCode::kInvalidArgument);
  const Scene s = detail::sceneOf(scene, params_.use_table ? table : std::nullopt, view);
  std::vector<char> claimed(s.faces.size(), 0);
  // The kept hypotheses first, refined from their last pose. An earlier view accepted each, so this
  // view need not confirm it again (verify's accepted_before); one this view contradicts is dropped.
  // One whose coverage reaches compete_coverage claims its faces; one below it competes in the set
  // with the view's new candidates, so that a model that explains its faces better, once the views
  // have measured more of them, takes them over.
  std::vector<Candidate> kept, contenders;
  std::vector<Recognition> out;
  const std::vector<char> none(s.faces.size(), 0);
  const Search search(index_->models, s, params_, none);
  for (const Recognition& r : previous) {
    const auto it = std::find_if(index_->models.begin(), index_->models.end(),
                                 [&](const Model& m) { return m.model->name == r.hypothesis.model; });
    if (it == index_->models.end()) continue;
    Candidate c;
    c.model = &*it;
    c.T = r.hypothesis.T_world_model;
    detail::refine(c, s, params_, &claimed);
    if (c.model->spin_point) c.T = detail::keepTurn(*c.model, r.hypothesis.T_world_model, c.T);
    if (!detail::verify(c, s, params_, view, true)) continue;
    // A view counts when it saw the object where the hypothesis puts it; the world model alone
    // (hidden faces kept) verifies it but does not confirm it.
    const bool seen = !detail::withView(view) || c.score.seen_samples >= kSeenSamples;
    c.kept_id = r.hypothesis.id;
    c.kept_views = r.views + (seen ? 1 : 0);
    if (c.score.coverage < params_.compete_coverage + detail::offTableCoverage(c)) {
      contenders.push_back(std::move(c));
      continue;
    }
    if (!search.consistent(c, kept, claimed)) continue;
    for (brep::FaceId id : c.explained) claimed[search.indexOf(id)] = 1;
    out.push_back(toRecognition(c, c.kept_id, c.kept_views));
    kept.push_back(std::move(c));
  }
  std::erase_if(contenders, [&](const Candidate& c) { return !search.consistent(c, kept, claimed); });
  // New objects among the faces no kept hypothesis claims, and the contenders among them.
  const std::vector<char> seeds_claimed = claimed;
  const auto found = Search(index_->models, s, params_, seeds_claimed).run(view, kept, claimed, std::move(contenders));
  for (const auto& c : found) {
    out.push_back(c.kept_id != 0 ? toRecognition(c, c.kept_id, c.kept_views) : toRecognition(c, next_id++, 1));
  }
  return out;
}

std::vector<Recognition> Recognizer::track(const brep::BRep& scene, const std::optional<brep::Plane>& table,
                                           const ViewEvidence* view) {
  tracked_ = follow(tracked_, next_id_, scene, table, view);
  return tracked_;
}

}  // namespace facet::recog
