// From segments to face polygons: crack borders traced on the pixel grid, split into runs by the
// label on the other side, lifted onto the planes (creases onto the intersection line of the two
// planes, corners onto the meeting point of three), simplified by Douglas–Peucker in metres, checked
// (face_polygons.cpp) and handed on as faces to build (build_robust.cpp).
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <set>
#include <unordered_map>

#include "facet/brep/geometry.hpp"
#include "facet/recon/reconstruct.hpp"
#include "recon/internal.hpp"

namespace facet::recon::internal {
namespace {

using Vec3 = Eigen::Vector3d;

// One traced border loop of a segment: vertex k is a pixel corner, edge k runs from vertex k to k+1.
struct LoopTrace {
  std::int32_t label = -1;
  std::vector<std::int64_t> corner;
  std::vector<Eigen::Vector2d> pos;  // image position of the vertex (nudged at saddle corners)
  std::vector<char> saddle;
  std::vector<std::int32_t> other;             // label across edge k (-1: nothing)
  std::vector<std::int64_t> own_px, other_px;  // pixels on both sides of edge k (-1 outside)
  double area = 0.0;                           // signed, image coordinates: > 0 outer, < 0 hole
};

struct Run {
  int start = 0;  // vertex index in the loop
  int len = 0;    // edges
  std::int32_t other = -1;
  bool closed = false;
};

class FaceBuilder {
 public:
  FaceBuilder(const OrganizedCloud& cloud, const Segmentation& seg, const sensor::PinholeCamera& K,
              const FaceParams& params, ReconstructResult& result)
      : cloud_(cloud), seg_(seg), K_(K), p_(params), res_(result), W_(seg.width), H_(seg.height) {}

  BuiltFaces run();

 private:
  std::int32_t lab(int u, int v) const {
    if (u < 0 || v < 0 || u >= W_ || v >= H_) return -1;
    return seg_.labels[static_cast<std::size_t>(v) * static_cast<std::size_t>(W_) + static_cast<std::size_t>(u)];
  }
  std::int64_t pixIndex(int u, int v) const {
    if (u < 0 || v < 0 || u >= W_ || v >= H_) return -1;
    return static_cast<std::int64_t>(v) * W_ + u;
  }
  std::int64_t cornerIndex(int i, int j) const { return static_cast<std::int64_t>(j) * (W_ + 1) + i; }
  Eigen::Vector2d cornerPos(std::int64_t c) const {
    return {static_cast<double>(c % (W_ + 1)) - 0.5, static_cast<double>(c / (W_ + 1)) - 0.5};
  }
  Vec3 ray(const Eigen::Vector2d& q) const { return {(q.x() - K_.cx) / K_.fx, (q.y() - K_.cy) / K_.fy, 1.0}; }
  const PlaneFit& plane(std::int32_t l) const { return seg_.segments[static_cast<std::size_t>(l)].plane; }
  bool isSaddle(std::int64_t c, std::int32_t A) const;
  void trace();
  std::vector<std::uint8_t> borderEdges() const;
  bool walkLoop(std::vector<std::uint8_t>& mask, std::size_t c0, int d0, LoopTrace& loop) const;
  double loopArea(const LoopTrace& loop) const;
  void splitRuns();
  std::pair<int, int> testCrease(const LoopTrace& loop, const Run& run) const;
  bool creased(std::int32_t a, std::int32_t b) const {
    return crease_pairs_.count({std::min(a, b), std::max(a, b)}) > 0;
  }
  // Segments of the 2 × 2 pixels around corner c joined to A by creases (sorted), and whether the
  // corner is a plain point inside a crease (only the two creased segments around it).
  // At most the four segments around a corner: a fixed array, no allocation per corner.
  struct Group {
    std::array<std::int32_t, 4> labels{};
    std::size_t count = 0;
    std::size_t size() const { return count; }
    std::int32_t front() const { return labels[0]; }
    std::int32_t operator[](std::size_t k) const { return labels[k]; }
    const std::int32_t* begin() const { return labels.data(); }
    const std::int32_t* end() const { return labels.data() + count; }
  };
  Group groupAt(std::int32_t A, std::int64_t c, bool& interior) const;
  bool creasedAt(std::int32_t a, std::int32_t b, std::int64_t c) const;
  Vec3 liftOwn(std::int32_t A, const Eigen::Vector2d& q, std::int64_t fallback_px) const;
  Vec3 junctionVertex(std::int32_t A, std::int64_t c, const Eigen::Vector2d& q, bool saddle, std::int64_t px);
  std::vector<Vec3> simplify(const std::vector<Vec3>& pts) const;
  std::vector<Vec3> liftLoop(std::size_t l);
  std::vector<Vec3> liftFreeLoop(const LoopTrace& loop, const std::vector<char>& skip) const;
  std::vector<std::vector<std::size_t>> holesByOuter(const std::vector<std::size_t>& outers,
                                                     const std::vector<std::size_t>& holes) const;
  void addFace(std::size_t s, std::size_t outer_loop, const std::vector<std::size_t>& hole_loops, BuiltFaces& out);
  std::vector<std::vector<Vec3>> liftHoles(const std::vector<std::size_t>& hole_loops, const brep::PlaneFrame& frame,
                                           brep::Polygon2& poly);
  bool addRepaired(const brep::Polygon2& poly, const brep::PlaneFrame& frame, std::size_t s, BuiltFaces& out);
  brep::Plane facePlane(std::size_t s) const {
    const PlaneFit& f = seg_.segments[s].plane;
    return {f.normal, f.offset_m};
  }
  double tolAt(const Vec3& a, const Vec3& b) const {
    return p_.simplify_tol_m + p_.simplify_tol_per_m * std::max(a.z(), b.z());
  }
  // Ring points closer than cleanTol merge; a vertex closer than touchTol to an edge it does not bound
  // touches it. Multiples of the builder's snap tolerance, so that a loop passing here survives welding.
  double cleanTol() const { return 2.0 * p_.snap_tol_m; }
  double touchTol() const { return 4.0 * p_.snap_tol_m; }

  const OrganizedCloud& cloud_;
  const Segmentation& seg_;
  sensor::PinholeCamera K_;
  const FaceParams& p_;
  ReconstructResult& res_;
  int W_, H_;
  std::vector<LoopTrace> loops_;
  std::vector<std::vector<Run>> runs_;
  std::set<std::pair<std::int32_t, std::int32_t>> crease_pairs_;
  std::unordered_map<std::int64_t, std::pair<bool, Vec3>> group_pos_;  // (corner, group root) → point
  std::unordered_map<std::int64_t, std::int64_t> corner_of_group_;     // planes of a corner → that corner
};

bool FaceBuilder::isSaddle(std::int64_t c, std::int32_t A) const {
  const int i = static_cast<int>(c % (W_ + 1)), j = static_cast<int>(c / (W_ + 1));
  const std::int32_t a = lab(i - 1, j - 1), b = lab(i, j - 1), cc = lab(i - 1, j), d = lab(i, j);
  return (a == A && d == A && b != A && cc != A) || (b == A && cc == A && a != A && d != A);
}

// Owner (left-hand, inside) and other pixel of the edge leaving corner (i, j) in direction d
// (0: +u, 1: +v, 2: -u, 3: -v).
std::pair<int, int> edgeOwner(int i, int j, int d) {
  switch (d) {
    case 0:
      return {i, j};
    case 1:
      return {i - 1, j};
    case 2:
      return {i - 1, j - 1};
    default:
      return {i, j - 1};
  }
}
std::pair<int, int> edgeAcross(int i, int j, int d) {
  switch (d) {
    case 0:
      return {i, j - 1};
    case 1:
      return {i, j};
    case 2:
      return {i - 1, j};
    default:
      return {i - 1, j - 1};
  }
}
constexpr int kDi[4] = {1, 0, -1, 0}, kDj[4] = {0, 1, 0, -1};  // corner step in direction d

// Per pixel corner, bit d set where a border edge of a segment leaves the corner in direction d.
std::vector<std::uint8_t> FaceBuilder::borderEdges() const {
  const auto W = static_cast<std::size_t>(W_), H = static_cast<std::size_t>(H_);
  const std::size_t stride = W + 1;  // corners per row
  std::vector<std::uint8_t> mask(stride * (H + 1), 0);
  const std::int32_t* labels = seg_.labels.data();
  for (std::size_t v = 0; v < H; ++v) {
    const std::int32_t* row = labels + v * W;
    const std::int32_t* up = v > 0 ? row - W : nullptr;
    const std::int32_t* down = v + 1 < H ? row + W : nullptr;
    std::uint8_t* top = mask.data() + v * stride;  // the corners above row v
    std::uint8_t* bottom = top + stride;           // and below it
    for (std::size_t u = 0; u < W; ++u) {
      const std::int32_t A = row[u];
      if (A < 0) continue;
      if (up == nullptr || up[u] != A) top[u] |= 1;
      if (u + 1 == W || row[u + 1] != A) top[u + 1] |= 2;
      if (down == nullptr || down[u] != A) bottom[u + 1] |= 4;
      if (u == 0 || row[u - 1] != A) bottom[u] |= 8;
    }
  }
  return mask;
}

// Walks the border of segment loop.label from corner c0 in direction d0 back to c0, recording each
// vertex and clearing the edges it takes from `mask`; false when the walk breaks off.
bool FaceBuilder::walkLoop(std::vector<std::uint8_t>& mask, std::size_t c0, int d0, LoopTrace& loop) const {
  const std::int32_t A = loop.label;
  const std::size_t nc = mask.size();
  int i = static_cast<int>(c0 % static_cast<std::size_t>(W_ + 1));
  int j = static_cast<int>(c0 / static_cast<std::size_t>(W_ + 1));
  int d = d0;
  for (;;) {
    const auto [pu, pv] = edgeOwner(i, j, d);
    const auto [qu, qv] = edgeAcross(i, j, d);
    const std::int64_t c = cornerIndex(i, j);
    Eigen::Vector2d q(i - 0.5, j - 0.5);
    const bool sad = isSaddle(c, A);
    if (sad) q += 0.5 * (Eigen::Vector2d(pu, pv) - q);  // a quarter pixel towards the owner pixel
    loop.corner.push_back(c);
    loop.pos.push_back(q);
    loop.saddle.push_back(sad ? 1 : 0);
    loop.other.push_back(lab(qu, qv));
    loop.own_px.push_back(pixIndex(pu, pv));
    loop.other_px.push_back(pixIndex(qu, qv));
    mask[static_cast<std::size_t>(c)] = static_cast<std::uint8_t>(mask[static_cast<std::size_t>(c)] & ~(1 << d));
    i += kDi[d];
    j += kDj[d];
    if (cornerIndex(i, j) == static_cast<std::int64_t>(c0)) return true;
    const std::size_t cn = static_cast<std::size_t>(cornerIndex(i, j));
    int next = -1, count = 0;
    for (int dd = 0; dd < 4; ++dd) {
      if (!((mask[cn] >> dd) & 1)) continue;
      const auto [wu, wv] = edgeOwner(i, j, dd);
      if (lab(wu, wv) != A) continue;
      ++count;
      if (next < 0 || (wu == pu && wv == pv)) next = dd;  // at a saddle, turn round the same pixel
    }
    if (count == 0 || loop.corner.size() > 4 * nc) return false;
    d = next;
  }
}

// Signed area in image coordinates, from the pixel corners: > 0 for an outer loop, < 0 for a hole.
double FaceBuilder::loopArea(const LoopTrace& loop) const {
  double twice = 0.0;
  const std::size_t n = loop.corner.size();
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Vector2d a = cornerPos(loop.corner[k]), b = cornerPos(loop.corner[(k + 1) % n]);
    twice += a.x() * b.y() - a.y() * b.x();
  }
  return 0.5 * twice;
}

// Every border loop of every segment, traced along the pixel cracks.
void FaceBuilder::trace() {
  std::vector<std::uint8_t> mask = borderEdges();
  for (std::size_t c0 = 0; c0 < mask.size(); ++c0) {
    while (mask[c0] != 0) {
      const int i0 = static_cast<int>(c0 % static_cast<std::size_t>(W_ + 1));
      const int j0 = static_cast<int>(c0 / static_cast<std::size_t>(W_ + 1));
      int d0 = 0;
      while (!((mask[c0] >> d0) & 1)) ++d0;
      const auto [ou, ov] = edgeOwner(i0, j0, d0);
      const std::int32_t A = lab(ou, ov);
      if (isSaddle(static_cast<std::int64_t>(c0), A)) break;  // traced through from a plain corner
      LoopTrace loop;
      loop.label = A;
      if (!walkLoop(mask, c0, d0, loop) || loop.corner.size() < 4) continue;
      loop.area = loopArea(loop);
      loops_.push_back(std::move(loop));
    }
  }
}

void FaceBuilder::splitRuns() {
  runs_.resize(loops_.size());
  for (std::size_t l = 0; l < loops_.size(); ++l) {
    const LoopTrace& loop = loops_[l];
    const int n = static_cast<int>(loop.corner.size());
    std::vector<int> breaks;
    for (int k = 0; k < n; ++k) {
      if (loop.other[static_cast<std::size_t>(k)] != loop.other[static_cast<std::size_t>((k + n - 1) % n)]) {
        breaks.push_back(k);
      }
    }
    auto& runs = runs_[l];
    if (breaks.empty()) {
      runs.push_back({0, n, loop.other[0], true});
      continue;
    }
    for (std::size_t b = 0; b < breaks.size(); ++b) {
      const int s = breaks[b], e = breaks[(b + 1) % breaks.size()];
      runs.push_back({s, (e - s + n) % n == 0 ? n : (e - s + n) % n, loop.other[static_cast<std::size_t>(s)], false});
    }
  }
  // Creases: a pair of segments is creased when one of their borders runs along the planes'
  // intersection line; each corner is checked again (creasedAt), since the same pair may also meet
  // at an occlusion border.
  for (std::size_t l = 0; l < loops_.size(); ++l) {
    const LoopTrace& loop = loops_[l];
    for (const Run& r : runs_[l]) {
      if (r.closed || r.other < 0 || loop.label > r.other) continue;
      const auto [passed, tested] = testCrease(loop, r);
      if (tested >= 4 && passed >= p_.crease_fraction_min * tested) crease_pairs_.insert({loop.label, r.other});
    }
  }
}

// Closest point on the line p0 + s e to the ray t r (t > 0); false when parallel or behind.
bool lineNearRay(const Vec3& p0, const Vec3& e, const Vec3& r, Vec3& x, double& dist) {
  const double a = e.dot(e), b = e.dot(r), c = r.dot(r), d = e.dot(p0), f = r.dot(p0);
  const double den = a * c - b * b;
  if (den <= 1e-12 * a * c) return false;
  const double s = (b * f - c * d) / den, t = (a * f - b * d) / den;
  if (!(t > 0)) return false;
  x = p0 + s * e;
  dist = (x - t * r).norm();
  return true;
}

bool planeLine(const PlaneFit& A, const PlaneFit& B, Vec3& p0, Vec3& e) {
  e = A.normal.cross(B.normal);
  const double e2 = e.squaredNorm();
  if (e2 < 1e-8) return false;
  p0 = (A.offset_m * B.normal - B.offset_m * A.normal).cross(e) / e2;
  return true;
}

std::pair<int, int> FaceBuilder::testCrease(const LoopTrace& loop, const Run& run) const {
  const PlaneFit& A = plane(loop.label);
  const PlaneFit& B = plane(run.other);
  if (std::abs(A.normal.dot(B.normal)) > std::cos(p_.crease_angle_min_rad)) return {0, 0};
  Vec3 p0, e;
  if (!planeLine(A, B, p0, e)) return {0, 0};
  const int n = static_cast<int>(loop.corner.size());
  const int samples = std::min(run.len, 48);
  int tested = 0, passed = 0;
  for (int s = 0; s < samples; ++s) {
    const int k = (run.start + (s * run.len) / samples) % n;
    const std::int64_t pa = loop.own_px[static_cast<std::size_t>(k)], pb = loop.other_px[static_cast<std::size_t>(k)];
    if (pa < 0 || pb < 0) continue;
    const Eigen::Vector3f& qa = cloud_.points[static_cast<std::size_t>(pa)];
    const Eigen::Vector3f& qb = cloud_.points[static_cast<std::size_t>(pb)];
    if (!OrganizedCloud::valid(qa) || !OrganizedCloud::valid(qb)) continue;
    ++tested;
    const Eigen::Vector2d mid = 0.5 * (cornerPos(loop.corner[static_cast<std::size_t>(k)]) +
                                       cornerPos(loop.corner[static_cast<std::size_t>((k + 1) % n)]));
    Vec3 x;
    double dist = 0.0;
    if (!lineNearRay(p0, e, ray(mid), x, dist)) continue;
    const double tol = p_.crease_gap_m + p_.crease_gap_per_m2 * x.z() * x.z();
    if (dist <= tol && std::abs(x.z() - qa.z()) <= tol && std::abs(x.z() - qb.z()) <= tol) ++passed;
  }
  return {passed, tested};
}

Vec3 FaceBuilder::liftOwn(std::int32_t A, const Eigen::Vector2d& q, std::int64_t fallback_px) const {
  const PlaneFit& f = plane(A);
  const Vec3 r = ray(q);
  const double den = f.normal.dot(r);
  if (std::abs(den) > 0.03 * r.norm()) {
    const double t = f.offset_m / den;
    if (t > 0) return t * r;
  }
  // Grazing view: project the measured point instead of intersecting the ray far away.
  if (fallback_px >= 0) {
    const Eigen::Vector3f& m = cloud_.points[static_cast<std::size_t>(fallback_px)];
    if (OrganizedCloud::valid(m)) {
      const Vec3 x = m.cast<double>();
      return x - (f.normal.dot(x) - f.offset_m) * f.normal;
    }
  }
  return f.centroid - (f.normal.dot(f.centroid) - f.offset_m) * f.normal + 1e-3 * r.normalized();
}

FaceBuilder::Group FaceBuilder::groupAt(std::int32_t A, std::int64_t c, bool& interior) const {
  const int i = static_cast<int>(c % (W_ + 1)), j = static_cast<int>(c / (W_ + 1));
  const std::int32_t around[4] = {lab(i - 1, j - 1), lab(i, j - 1), lab(i - 1, j), lab(i, j)};
  Group group;
  group.labels[group.count++] = A;
  for (std::size_t k = 0; k < group.count; ++k) {
    for (const std::int32_t x : around) {
      if (x >= 0 && std::find(group.begin(), group.end(), x) == group.end() && creasedAt(group[k], x, c)) {
        group.labels[group.count++] = x;
      }
    }
  }
  for (std::size_t k = 1; k < group.count; ++k) {  // sorted (at most four: insertion)
    for (std::size_t m = k; m > 0 && group.labels[m - 1] > group.labels[m]; --m)
      std::swap(group.labels[m - 1], group.labels[m]);
  }
  interior = group.size() == 2;
  for (const std::int32_t x : around) interior = interior && (x == group[0] || x == group[1]);
  return group;
}
bool FaceBuilder::creasedAt(std::int32_t a, std::int32_t b, std::int64_t c) const {
  if (!creased(a, b)) return false;
  Vec3 p0, e, x;
  double dist = 0.0;
  if (!planeLine(plane(a), plane(b), p0, e) || !lineNearRay(p0, e, ray(cornerPos(c)), x, dist)) return false;
  const double tol = p_.crease_gap_m + p_.crease_gap_per_m2 * x.z() * x.z();
  if (dist > tol) return false;
  const int i = static_cast<int>(c % (W_ + 1)), j = static_cast<int>(c / (W_ + 1));
  int measured = 0;
  for (int dj = -1; dj <= 0; ++dj) {
    for (int di = -1; di <= 0; ++di) {
      const std::int32_t l = lab(i + di, j + dj);
      if (l != a && l != b) continue;
      const Eigen::Vector3f& q = cloud_.points[static_cast<std::size_t>(pixIndex(i + di, j + dj))];
      if (!OrganizedCloud::valid(q)) continue;
      ++measured;
      if (std::abs(q.z() - x.z()) > tol) return false;
    }
  }
  return measured > 0;
}

Vec3 FaceBuilder::junctionVertex(std::int32_t A, std::int64_t c, const Eigen::Vector2d& q, bool saddle,
                                 std::int64_t px) {
  if (saddle) return liftOwn(A, q, px);
  bool interior = false;
  const Group group = groupAt(A, c, interior);
  if (group.size() < 2) return liftOwn(A, q, px);
  const std::int64_t key = c * 65536 + group.front();
  auto it = group_pos_.find(key);
  if (it == group_pos_.end()) {
    const Vec3 r = ray(cornerPos(c));
    Vec3 x = Vec3::Zero();
    bool ok = false;
    if (group.size() == 2) {
      Vec3 p0, e;
      double dist = 0.0;
      ok = planeLine(plane(group[0]), plane(group[1]), p0, e) && lineNearRay(p0, e, r, x, dist) &&
           dist <= p_.corner_dist_max_m;
    } else {
      Eigen::Matrix3d NtN = Eigen::Matrix3d::Zero();
      Vec3 Ntd = Vec3::Zero();
      for (std::int32_t g : group) {
        NtN += plane(g).normal * plane(g).normal.transpose();
        Ntd += plane(g).normal * plane(g).offset_m;
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(NtN);
      // Planes meet in one point: a second corner of the same planes would make a loop touch itself.
      std::int64_t triple = 0;
      for (std::int32_t g : group) triple = triple * 65536 + g;
      const bool first_use = corner_of_group_.emplace(triple, c).first->second == c;
      if (first_use && es.eigenvalues()[0] > 0.02) {
        x = NtN.ldlt().solve(Ntd);
        const double t = x.dot(r) / r.dot(r);
        ok = t > 0 && (x - t * r).norm() <= p_.corner_dist_max_m;
        for (std::int32_t g : group) ok = ok && std::abs(plane(g).normal.dot(x) - plane(g).offset_m) <= 2e-4;
      }
    }
    if (!ok) ++res_.corner_fallbacks;
    it = group_pos_.emplace(key, std::make_pair(ok, x)).first;
  }
  return it->second.first ? it->second.second : liftOwn(A, q, px);
}

std::vector<Vec3> FaceBuilder::simplify(const std::vector<Vec3>& pts) const {
  // Douglas–Peucker on an open polyline; both ends kept.
  const std::size_t n = pts.size();
  if (n <= 2) return pts;
  std::vector<char> keep(n, 0);
  keep.front() = keep.back() = 1;
  std::vector<std::pair<std::size_t, std::size_t>> stack{{0, n - 1}};
  while (!stack.empty()) {
    const auto [a, b] = stack.back();
    stack.pop_back();
    if (b <= a + 1) continue;
    const Vec3 ab = pts[b] - pts[a];
    const double len2 = ab.squaredNorm();
    double worst = -1.0;
    std::size_t wi = a;
    for (std::size_t k = a + 1; k < b; ++k) {
      const Vec3 ak = pts[k] - pts[a];
      const double d = len2 > 0 ? (ak - (ak.dot(ab) / len2) * ab).norm() : ak.norm();
      if (d > worst) {
        worst = d;
        wi = k;
      }
    }
    if (worst > tolAt(pts[a], pts[b])) {
      keep[wi] = 1;
      stack.emplace_back(a, wi);
      stack.emplace_back(wi, b);
    }
  }
  std::vector<Vec3> out;
  for (std::size_t k = 0; k < n; ++k) {
    if (keep[k]) out.push_back(pts[k]);
  }
  return out;
}

// A loop becomes: shared vertices where creased segments meet (kept at crease ends and corners,
// skipped inside a crease, so the crease is one straight edge on the planes' intersection line), and
// between them the border lifted onto the own plane and simplified.
std::vector<Vec3> FaceBuilder::liftLoop(std::size_t l) {
  const LoopTrace& loop = loops_[l];
  const std::int32_t A = loop.label;
  const std::size_t n = loop.corner.size();
  std::vector<char> fixed(n, 0), skip(n, 0);
  bool any_fixed = false;
  for (std::size_t k = 0; k < n; ++k) {
    if (loop.saddle[k]) continue;
    bool interior = false;
    if (groupAt(A, loop.corner[k], interior).size() >= 2) {
      (interior ? skip : fixed)[k] = 1;
      any_fixed = any_fixed || !interior;
    }
  }
  if (!any_fixed) return liftFreeLoop(loop, skip);
  std::vector<Vec3> ring;
  std::size_t start = 0;
  while (!fixed[start]) ++start;
  std::vector<Vec3> stretch;
  for (std::size_t m = 0; m <= n; ++m) {
    const std::size_t k = (start + m) % n;
    if (skip[k]) continue;
    if (fixed[k]) {
      const Vec3 v = junctionVertex(A, loop.corner[k], loop.pos[k], false, loop.own_px[k]);
      if (!stretch.empty()) {
        stretch.push_back(v);
        stretch = simplify(stretch);
        ring.insert(ring.end(), stretch.begin(), stretch.end() - 1);
      }
      stretch.assign(1, v);
      continue;
    }
    stretch.push_back(liftOwn(A, loop.pos[k], loop.own_px[k]));
  }
  return ring;
}

// A loop without shared vertices: lifted onto the own plane, cut at the point farthest from the
// first, and the two halves simplified (Douglas–Peucker keeps both ends of a polyline).
std::vector<Vec3> FaceBuilder::liftFreeLoop(const LoopTrace& loop, const std::vector<char>& skip) const {
  std::vector<Vec3> ring;
  std::vector<Vec3> pts;
  for (std::size_t k = 0; k < loop.corner.size(); ++k) {
    if (!skip[k]) pts.push_back(liftOwn(loop.label, loop.pos[k], loop.own_px[k]));
  }
  if (pts.size() < 3) return ring;
  std::size_t far = 0;
  for (std::size_t k = 0; k < pts.size(); ++k) {
    if ((pts[k] - pts[0]).squaredNorm() > (pts[far] - pts[0]).squaredNorm()) far = k;
  }
  std::vector<Vec3> first(pts.begin(), pts.begin() + static_cast<std::ptrdiff_t>(far) + 1);
  std::vector<Vec3> second(pts.begin() + static_cast<std::ptrdiff_t>(far), pts.end());
  second.push_back(pts[0]);
  first = simplify(first);
  second = simplify(second);
  ring.insert(ring.end(), first.begin(), first.end() - 1);
  ring.insert(ring.end(), second.begin(), second.end() - 1);
  return ring;
}

// Holes belong to the outer loop that contains them in the image (usually there is one outer).
std::vector<std::vector<std::size_t>> FaceBuilder::holesByOuter(const std::vector<std::size_t>& outers,
                                                                const std::vector<std::size_t>& holes) const {
  std::vector<std::vector<std::size_t>> holes_of(outers.size());
  for (std::size_t h : holes) {
    std::size_t best = 0;
    if (outers.size() > 1) {
      const Eigen::Vector2d q = loops_[h].pos[0];
      for (std::size_t o = 0; o < outers.size(); ++o) {
        if (brep::contains(loops_[outers[o]].pos, q)) best = o;
      }
    }
    holes_of[best].push_back(h);
  }
  return holes_of;
}

// The holes of a face lifted and cleaned: in 3D (returned) and in the face's plane frame (added to
// `poly`). Speckle holes (a few missing pixels) are not worth a loop.
std::vector<std::vector<Vec3>> FaceBuilder::liftHoles(const std::vector<std::size_t>& hole_loops,
                                                      const brep::PlaneFrame& frame, brep::Polygon2& poly) {
  std::vector<std::vector<Vec3>> holes3;
  for (std::size_t h : hole_loops) {
    std::vector<Vec3> ring = liftLoop(h);
    cleanRing(ring, cleanTol());
    brep::Ring2 r2;
    for (const Vec3& x : ring) r2.push_back(frame.toPlane(x));
    if (r2.size() < 3 || std::abs(brep::signedArea(r2)) < p_.min_hole_area_m2) continue;
    poly.holes.push_back(std::move(r2));
    holes3.push_back(std::move(ring));
  }
  return holes3;
}

// The face of segment s bounded by one of its outer loops and that loop's holes, added to `out` when
// it is large enough and valid, or repaired; what is left out is counted.
void FaceBuilder::addFace(std::size_t s, std::size_t outer_loop, const std::vector<std::size_t>& hole_loops,
                          BuiltFaces& out) {
  const PlaneFit& fit = plane(static_cast<std::int32_t>(s));
  const double cos_incidence = std::abs(fit.normal.dot(fit.centroid)) / std::max(fit.centroid.norm(), 1e-12);
  if (cos_incidence < std::cos(p_.max_incidence_rad)) {
    ++res_.dropped_grazing;
    return;
  }
  const brep::Plane pl = facePlane(s);
  std::vector<Vec3> outer = liftLoop(outer_loop);
  cleanRing(outer, cleanTol());
  if (outer.size() < 3) {
    ++res_.dropped_invalid;
    return;
  }
  const brep::PlaneFrame frame = brep::PlaneFrame::of(pl, outer.front());
  brep::Polygon2 poly;
  for (const Vec3& x : outer) poly.outer.push_back(frame.toPlane(x));
  if (std::abs(brep::signedArea(poly.outer)) < p_.min_area_m2) {
    ++res_.dropped_small;
    return;
  }
  std::vector<std::vector<Vec3>> holes3 = liftHoles(hole_loops, frame, poly);
  if (validPolygon(poly, touchTol())) {
    if (brep::area(poly) < p_.min_area_m2) {
      ++res_.dropped_small;
      return;
    }
    brep::FaceInput in;
    in.plane = pl;
    in.outer = std::move(outer);
    in.holes = std::move(holes3);
    in.support = seg_.segments[s].pixels;
    out.add(std::move(in), s);
    return;
  }
  // Simplification made the border cross itself: let Clipper split it into simple pieces
  // (vertices move by < 1 nm, well inside the builder's snap tolerance).
  ++res_.repaired_faces;
  if (!addRepaired(poly, frame, s, out)) ++res_.dropped_invalid;
}

// The largest simple piece of a self-crossing polygon, slivers and holes that do not fit removed;
// false when nothing valid is left. Only the largest: pieces of one segment touch each other, and
// touching faces of one plane make the builder's T-junction split fold a loop back onto itself.
bool FaceBuilder::addRepaired(const brep::Polygon2& poly, const brep::PlaneFrame& frame, std::size_t s,
                              BuiltFaces& out) {
  const double touch = touchTol();
  bool any = false;
  std::vector<brep::Polygon2> pieces = repairPolygon(poly);
  std::sort(pieces.begin(), pieces.end(),
            [](const brep::Polygon2& a, const brep::Polygon2& b) { return brep::area(a) > brep::area(b); });
  if (pieces.size() > 1) pieces.resize(1);
  for (brep::Polygon2& piece : pieces) {
    removeNearTouches(piece.outer, touch);
    for (auto& hole : piece.holes) removeNearTouches(hole, touch);
    if (brep::area(piece) < p_.min_area_m2) continue;
    if (!validPolygon(piece, touch) && !brep::selfIntersects(piece.outer) && !nearlyTouches(piece.outer, touch)) {
      piece = keepFittingHoles(piece, touch);  // keep the face, give up the holes that still do not fit
    }
    if (!validPolygon(piece, touch)) {
      continue;
    }
    brep::FaceInput in;
    in.plane = facePlane(s);
    for (const auto& q : piece.outer) in.outer.push_back(frame.toWorld(q));
    for (const auto& hole : piece.holes) {
      in.holes.emplace_back();
      for (const auto& q : hole) in.holes.back().push_back(frame.toWorld(q));
    }
    in.support = seg_.segments[s].pixels;
    out.add(std::move(in), s);
    any = true;
  }
  return any;
}

// Faces from the segments: border loops traced and split into runs by the label across, then each
// outer loop with its holes lifted onto the plane; a segment without a plane or outer loop is dropped.
BuiltFaces FaceBuilder::run() {
  trace();
  splitRuns();
  // Loops of each segment: outer loops (positive area) and holes.
  const std::size_t ns = seg_.segments.size();
  std::vector<std::vector<std::size_t>> outers(ns), holes(ns);
  for (std::size_t l = 0; l < loops_.size(); ++l) {
    (loops_[l].area > 0 ? outers : holes)[static_cast<std::size_t>(loops_[l].label)].push_back(l);
  }
  BuiltFaces out;
  for (std::size_t s = 0; s < ns; ++s) {
    if (!seg_.segments[s].plane.ok || outers[s].empty()) {
      if (seg_.segments[s].pixels > 0) ++res_.dropped_invalid;  // dissolved strips have no pixels left
      continue;
    }
    const std::vector<std::vector<std::size_t>> holes_of = holesByOuter(outers[s], holes[s]);
    for (std::size_t o = 0; o < outers[s].size(); ++o) addFace(s, outers[s][o], holes_of[o], out);
  }
  return out;
}

}  // namespace

BuiltFaces buildFaces(const OrganizedCloud& cloud, const Segmentation& seg, const sensor::PinholeCamera& K,
                      const FaceParams& params, ReconstructResult& result) {
  FaceBuilder builder(cloud, seg, K, params, result);
  return builder.run();
}

}  // namespace facet::recon::internal
