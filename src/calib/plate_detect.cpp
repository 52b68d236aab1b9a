// The dot plate found in a grey image (steps in plate_image.hpp). The grid is grown from blob
// centroids; only the dots it keeps get sub-pixel centres.
#include "calib/internal/homography.hpp"
#include "core/image_io.hpp"
#include "facet/calib/plate_image.hpp"
#include "facet/core/error.hpp"

#include <fmt/format.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Cholesky>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <utility>

namespace facet::calib {

namespace {

constexpr int kNeighbours = 8;              // nearest blobs considered around a grid dot
constexpr double kOppositeTolerance = 0.2;  // |v_a + v_b| / |v_a| of two opposite neighbours
constexpr double kMinBasisSine = 0.5;       // the grid's two directions at least 30° apart
constexpr int kMaxSeeds = 200;
constexpr double kRoughResidualPitch = 0.25;  // blob centroids off the grid's homography, in pitches
constexpr int kCloseIterations = 8;
constexpr double kAreaSlackLog = 1.2;  // log of the area factor a dot may lie off its kind
constexpr int kMinIdentityMargin = 4;  // the next placement fits this much worse (rendered sets: ≥ 10)
constexpr long kMinEachKind = 3;       // markers and plain dots needed to read the code
constexpr int kMinSpan = 3;            // rows and columns the read must cover
constexpr double kHalfwayShare = 0.3;  // of the grid's dots with a free dot halfway: a double step
constexpr int kCircleSamples = 64;     // rim samples of a dot for its perspective shift
constexpr double kMinContrast = 10.0;  // grey levels between a dot and its background

struct Blob {
  Eigen::Vector2d c;  // centroid of the thresholded pixels
  double area = 0.0;
  int label = 0;
  cv::Rect box;
  std::vector<int> near;  // up to kNeighbours nearest blobs, nearest first
};

using Node = std::pair<int, int>;  // grid position (i, j)

struct Grid {
  std::map<Node, int> blob_at;                      // grid position → blob index
  Eigen::Matrix3d H = Eigen::Matrix3d::Identity();  // grid (i, j) → pixels
};

std::vector<Blob> findBlobs(const cv::Mat& img, const PlateDetectionParams& p, cv::Mat& labels) {
  cv::Mat bin;
  cv::adaptiveThreshold(img, bin, 255, cv::ADAPTIVE_THRESH_MEAN_C, cv::THRESH_BINARY_INV, p.threshold_block_px,
                        p.threshold_offset);
  cv::Mat stats, centroids;
  const int n = cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8, CV_32S);
  std::vector<Blob> blobs;
  for (int k = 1; k < n; ++k) {
    Blob b;
    b.label = k;
    b.area = stats.at<int>(k, cv::CC_STAT_AREA);
    b.box = cv::Rect(stats.at<int>(k, cv::CC_STAT_LEFT), stats.at<int>(k, cv::CC_STAT_TOP),
                     stats.at<int>(k, cv::CC_STAT_WIDTH), stats.at<int>(k, cv::CC_STAT_HEIGHT));
    if (b.area < p.min_blob_area_px || b.area > p.max_blob_area_px) continue;
    if (b.area < p.min_blob_fill * b.box.area()) continue;
    if (std::max(b.box.width, b.box.height) > 5 * std::min(b.box.width, b.box.height)) continue;
    // A dot cut by the border has a shifted centre: not a dot.
    if (b.box.x == 0 || b.box.y == 0 || b.box.x + b.box.width == img.cols || b.box.y + b.box.height == img.rows)
      continue;
    b.c = Eigen::Vector2d(centroids.at<double>(k, 0), centroids.at<double>(k, 1));
    blobs.push_back(b);
  }
  for (std::size_t a = 0; a < blobs.size(); ++a) {
    std::vector<std::pair<double, int>> d;
    for (std::size_t b = 0; b < blobs.size(); ++b)
      if (a != b) d.emplace_back((blobs[b].c - blobs[a].c).squaredNorm(), static_cast<int>(b));
    const std::size_t k = std::min<std::size_t>(kNeighbours, d.size());
    std::partial_sort(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k), d.end());
    for (std::size_t i = 0; i < k; ++i) blobs[a].near.push_back(d[i].second);
  }
  return blobs;
}

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// Two grid directions from opposite pairs of neighbours, shortest first; nullopt where the blob's
// neighbourhood is not a grid.
std::optional<std::pair<Eigen::Vector2d, Eigen::Vector2d>> seedBasis(const std::vector<Blob>& blobs, int b) {
  std::vector<Eigen::Vector2d> steps;
  const Blob& s = blobs[static_cast<std::size_t>(b)];
  for (std::size_t x = 0; x < s.near.size(); ++x)
    for (std::size_t y = x + 1; y < s.near.size(); ++y) {
      const Eigen::Vector2d va = blobs[static_cast<std::size_t>(s.near[x])].c - s.c;
      const Eigen::Vector2d vb = blobs[static_cast<std::size_t>(s.near[y])].c - s.c;
      if ((va + vb).norm() < kOppositeTolerance * va.norm()) steps.push_back(0.5 * (va - vb));
    }
  std::sort(steps.begin(), steps.end(), [](const auto& l, const auto& r) { return l.norm() < r.norm(); });
  for (std::size_t x = 0; x < steps.size(); ++x)
    for (std::size_t y = x + 1; y < steps.size(); ++y)
      if (std::abs(cross2(steps[x], steps[y])) > kMinBasisSine * steps[x].norm() * steps[y].norm() &&
          steps[y].norm() < 2.0 * steps[x].norm())
        return std::make_pair(steps[x], steps[y]);
  return std::nullopt;
}

// The unused blob nearest to `pred` within `radius`, among `candidates` (all blobs when empty).
int nearestFree(const std::vector<Blob>& blobs, const std::vector<char>& used, const Eigen::Vector2d& pred,
                double radius, const std::vector<int>* candidates) {
  int best = -1;
  double best_d = radius * radius;
  auto consider = [&](int k) {
    if (used[static_cast<std::size_t>(k)]) return;
    const double d = (blobs[static_cast<std::size_t>(k)].c - pred).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = k;
    }
  };
  if (candidates) {
    for (int k : *candidates) consider(k);
  } else {
    for (std::size_t k = 0; k < blobs.size(); ++k) consider(static_cast<int>(k));
  }
  return best;
}

bool fitGridHomography(const std::vector<Blob>& blobs, Grid& g) {
  if (g.blob_at.size() < 4) return false;
  std::vector<Eigen::Vector2d> src, dst;
  for (const auto& [node, b] : g.blob_at) {
    src.emplace_back(node.first, node.second);
    dst.push_back(blobs[static_cast<std::size_t>(b)].c);
  }
  try {
    g.H = internal::fitHomography(src, dst);
  } catch (const Error&) {
    return false;
  }
  return g.H.allFinite();
}

double localPitch(const Eigen::Matrix3d& H, const Node& n) {
  const Eigen::Vector2d p = internal::applyHomography(H, Eigen::Vector2d(n.first, n.second));
  return std::min((internal::applyHomography(H, Eigen::Vector2d(n.first + 1, n.second)) - p).norm(),
                  (internal::applyHomography(H, Eigen::Vector2d(n.first, n.second + 1)) - p).norm());
}

// Grows a grid from `seed`, one pitch at a time, each step predicted from the dot behind it (or the
// local directions where there is none).
Grid growGrid(const std::vector<Blob>& blobs, int seed, const std::pair<Eigen::Vector2d, Eigen::Vector2d>& basis,
              std::vector<char>& used, double tolerance) {
  Grid g;
  std::map<Node, std::array<Eigen::Vector2d, 2>> dirs;
  std::vector<Node> queue = {{0, 0}};
  g.blob_at[{0, 0}] = seed;
  dirs[{0, 0}] = {basis.first, basis.second};
  used[static_cast<std::size_t>(seed)] = 1;
  const std::array<Node, 4> steps = {Node{1, 0}, Node{-1, 0}, Node{0, 1}, Node{0, -1}};
  for (std::size_t q = 0; q < queue.size(); ++q) {
    const Node n = queue[q];
    const int b = g.blob_at[n];
    const Eigen::Vector2d p = blobs[static_cast<std::size_t>(b)].c;
    for (const Node& s : steps) {
      const Node t{n.first + s.first, n.second + s.second};
      if (g.blob_at.count(t)) continue;
      const Node back{n.first - s.first, n.second - s.second};
      const auto& e = dirs[n];
      Eigen::Vector2d pred = p + s.first * e[0] + s.second * e[1];
      if (auto it = g.blob_at.find(back); it != g.blob_at.end())
        pred = 2.0 * p - blobs[static_cast<std::size_t>(it->second)].c;
      const double radius = tolerance * (pred - p).norm();
      const int k = nearestFree(blobs, used, pred, radius, &blobs[static_cast<std::size_t>(b)].near);
      if (k < 0) continue;
      used[static_cast<std::size_t>(k)] = 1;
      g.blob_at[t] = k;
      std::array<Eigen::Vector2d, 2> et = e;
      const Eigen::Vector2d step = blobs[static_cast<std::size_t>(k)].c - p;
      if (s.first != 0)
        et[0] = s.first * step;
      else
        et[1] = s.second * step;
      dirs[t] = et;
      queue.push_back(t);
    }
  }
  return g;
}

// Closes the grid over the homography's predictions (dots the growth could not reach past a gap)
// and drops dots off it; the grid spans at most rows + cols in both directions (a sheared grid's
// coordinates run that far).
void closeGrid(const std::vector<Blob>& blobs, Grid& g, std::vector<char>& used, double tolerance, int max_span) {
  for (int it = 0; it < kCloseIterations; ++it) {
    if (!fitGridHomography(blobs, g)) return;
    bool changed = false;
    for (auto i = g.blob_at.begin(); i != g.blob_at.end();) {
      const Eigen::Vector2d pred = internal::applyHomography(g.H, Eigen::Vector2d(i->first.first, i->first.second));
      if ((blobs[static_cast<std::size_t>(i->second)].c - pred).norm() >
          kRoughResidualPitch * localPitch(g.H, i->first)) {
        used[static_cast<std::size_t>(i->second)] = 0;
        i = g.blob_at.erase(i);
        changed = true;
      } else {
        ++i;
      }
    }
    // Grown along a double step (every other row): free dots halfway between the grid's own.
    for (int axis = 0; axis < 2 && !changed; ++axis) {
      std::size_t halfway = 0;
      for (const auto& [n, b] : g.blob_at) {
        const Eigen::Vector2d h(n.first + (axis == 0 ? 0.5 : 0.0), n.second + (axis == 1 ? 0.5 : 0.0));
        const double radius = 0.5 * tolerance * localPitch(g.H, n);
        if (nearestFree(blobs, used, internal::applyHomography(g.H, h), radius,
                        &blobs[static_cast<std::size_t>(b)].near) >= 0)
          ++halfway;
      }
      if (static_cast<double>(halfway) < kHalfwayShare * static_cast<double>(g.blob_at.size())) continue;
      std::map<Node, int> doubled;
      for (const auto& [n, b] : g.blob_at)
        doubled[axis == 0 ? Node{2 * n.first, n.second} : Node{n.first, 2 * n.second}] = b;
      g.blob_at = std::move(doubled);
      changed = true;
    }
    if (changed) continue;
    int imin = INT32_MAX, imax = INT32_MIN, jmin = INT32_MAX, jmax = INT32_MIN;
    for (const auto& [n, b] : g.blob_at) {
      imin = std::min(imin, n.first), imax = std::max(imax, n.first);
      jmin = std::min(jmin, n.second), jmax = std::max(jmax, n.second);
    }
    for (int i = imin - 1; i <= imax + 1; ++i)
      for (int j = jmin - 1; j <= jmax + 1; ++j) {
        if (g.blob_at.count({i, j})) continue;
        if (std::max(imax, i) - std::min(imin, i) + 1 > max_span ||
            std::max(jmax, j) - std::min(jmin, j) + 1 > max_span)
          continue;
        const Eigen::Vector2d pred = internal::applyHomography(g.H, Eigen::Vector2d(i, j));
        const int k = nearestFree(blobs, used, pred, tolerance * localPitch(g.H, {i, j}), nullptr);
        if (k < 0) continue;
        used[static_cast<std::size_t>(k)] = 1;
        g.blob_at[{i, j}] = k;
        changed = true;
      }
    if (!changed) break;
  }
  fitGridHomography(blobs, g);
}

// All grids among the blobs, largest first (each blob in at most one).
std::vector<Grid> findGrids(const std::vector<Blob>& blobs, const PlateDetectionParams& p, int max_span) {
  std::vector<char> taken(blobs.size(), 0);
  std::vector<Grid> grids;
  int seeds = 0;
  while (seeds < kMaxSeeds) {
    std::optional<Grid> best;
    std::vector<char> best_used;
    for (std::size_t b = 0; b < blobs.size() && seeds < kMaxSeeds; ++b) {
      if (taken[b]) continue;
      const auto basis = seedBasis(blobs, static_cast<int>(b));
      if (!basis) continue;
      ++seeds;
      std::vector<char> used = taken;
      Grid g = growGrid(blobs, static_cast<int>(b), *basis, used, p.grid_tolerance);
      if (g.blob_at.size() < kMinSeenDots) continue;
      closeGrid(blobs, g, used, p.grid_tolerance, max_span);
      if (!best || g.blob_at.size() > best->blob_at.size()) {
        best = std::move(g);
        best_used = std::move(used);
      }
      // A grid that already holds most blobs near it is the answer from any of its seeds.
      if (static_cast<double>(best->blob_at.size()) >= 0.5 * static_cast<double>(blobs.size())) break;
    }
    if (!best || best->blob_at.size() < kMinSeenDots) break;
    for (const auto& [n, b] : best->blob_at) taken[static_cast<std::size_t>(b)] = 1;
    grids.push_back(std::move(*best));
  }
  return grids;
}

// Markers by area per grid cell: two clusters in log area, started at the plate's own ratio.
std::map<Node, bool> readMarkers(const std::vector<Blob>& blobs, const Grid& g, const DotPlate& plate) {
  const double cell = plate.spacing_m * plate.spacing_m;
  const double plain = std::log(0.25 * std::numbers::pi * plate.dot_diameter_m * plate.dot_diameter_m / cell);
  const double marker = std::log(0.25 * std::numbers::pi * plate.marker_diameter_m * plate.marker_diameter_m / cell);
  std::map<Node, double> ratio;
  for (const auto& [n, b] : g.blob_at) {
    const Eigen::Vector2d p = internal::applyHomography(g.H, Eigen::Vector2d(n.first, n.second));
    const Eigen::Vector2d di = internal::applyHomography(g.H, Eigen::Vector2d(n.first + 1, n.second)) - p;
    const Eigen::Vector2d dj = internal::applyHomography(g.H, Eigen::Vector2d(n.first, n.second + 1)) - p;
    ratio[n] = std::log(blobs[static_cast<std::size_t>(b)].area / std::max(1e-9, std::abs(cross2(di, dj))));
  }
  double lo = plain, hi = marker;
  for (int it = 0; it < 10; ++it) {
    double s_lo = 0, s_hi = 0;
    int n_lo = 0, n_hi = 0;
    for (const auto& [n, r] : ratio) {
      if (r < 0.5 * (lo + hi))
        s_lo += r, ++n_lo;
      else
        s_hi += r, ++n_hi;
    }
    if (n_lo == 0 || n_hi == 0) break;
    lo = s_lo / n_lo, hi = s_hi / n_hi;
  }
  // Clusters that collapsed (one kind only in view): the plate's own threshold.
  const double threshold = hi - lo > 0.5 * (marker - plain) ? 0.5 * (lo + hi) : 0.5 * (plain + marker);
  // A blob far smaller than a plain dot or far larger than a marker is not a dot of the plate.
  std::map<Node, bool> out;
  for (const auto& [n, r] : ratio)
    if (r > plain - kAreaSlackLog && r < marker + kAreaSlackLog) out[n] = r > threshold;
  return out;
}

// How the grid's (i, j) map onto the plate's (col, row): the grid was grown along any two short
// steps, which under a skewed view may be a row and a diagonal, so the map is any integer matrix of
// determinant ±1 with entries in {−1, 0, 1} (the 8 turns and mirrors among them).
using Transform = std::array<int, 4>;  // row-major 2 × 2

const std::vector<Transform>& gridTransforms() {
  static const std::vector<Transform> all = [] {
    std::vector<Transform> out;
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b)
        for (int c = -1; c <= 1; ++c)
          for (int d = -1; d <= 1; ++d)
            if (std::abs(a * d - b * c) == 1) out.push_back({a, b, c, d});
    return out;
  }();
  return all;
}

Node applyTransform(const Transform& t, const Node& n) {
  return {t[0] * n.first + t[1] * n.second, t[2] * n.first + t[3] * n.second};
}

// A placement of the grid on the plate: plate (col, row) = T · (i, j) + offset.
struct Placement {
  Transform transform = {1, 0, 0, 1};
  int c0 = 0, r0 = 0;
  int score = INT32_MAX;  // markers read wrong + grid dots off the plate
  int mismatches = 0;
  bool front = true;  // the plate seen from its front under this placement
};

struct Identity {
  Placement best_front, second_front, best_mirror;
};

// Scores every placement; `lattice_det` is the sign of the grid's own orientation in the image.
Identity identify(const std::map<Node, bool>& markers, const DotPlate& plate, double lattice_det) {
  Identity id;
  for (const Transform& t : gridTransforms()) {
    // The image's (u, v) against the plate's (x, y): front views turn the orientation over
    // (v points down, the plate's y along it seen from +z), so det < 0 is the front.
    const double det_t = t[0] * t[3] - t[1] * t[2];
    const bool front = lattice_det * det_t < 0.0;
    std::vector<std::pair<Node, bool>> pts;
    int cmin = INT32_MAX, cmax = INT32_MIN, rmin = INT32_MAX, rmax = INT32_MIN;
    for (const auto& [n, m] : markers) {
      const Node p = applyTransform(t, n);
      pts.emplace_back(p, m);
      cmin = std::min(cmin, p.first), cmax = std::max(cmax, p.first);
      rmin = std::min(rmin, p.second), rmax = std::max(rmax, p.second);
    }
    for (int c0 = -cmax; c0 <= plate.cols - 1 - cmin; ++c0)
      for (int r0 = -rmax; r0 <= plate.rows - 1 - rmin; ++r0) {
        Placement pl{t, c0, r0, 0, 0, front};
        for (const auto& [p, m] : pts) {
          const int c = p.first + c0, r = p.second + r0;
          if (c < 0 || c >= plate.cols || r < 0 || r >= plate.rows) {
            ++pl.score;
            continue;
          }
          const bool want = plate.code[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)] == 'O';
          if (want != m) ++pl.score, ++pl.mismatches;
        }
        if (front) {
          if (pl.score < id.best_front.score) {
            id.second_front = id.best_front;
            id.best_front = pl;
          } else if (pl.score < id.second_front.score) {
            id.second_front = pl;
          }
        } else if (pl.score < id.best_mirror.score) {
          id.best_mirror = pl;
        }
      }
  }
  return id;
}

int allowedScore(std::size_t n) { return std::max(1, static_cast<int>(n / 10)); }

// The smaller extent, in plate rows or columns, of the grid's dots under a placement's transform.
int spanOf(const std::map<Node, bool>& markers, const Transform& t) {
  int cmin = INT32_MAX, cmax = INT32_MIN, rmin = INT32_MAX, rmax = INT32_MIN;
  for (const auto& [n, m] : markers) {
    const Node p = applyTransform(t, n);
    cmin = std::min(cmin, p.first), cmax = std::max(cmax, p.first);
    rmin = std::min(rmin, p.second), rmax = std::max(rmax, p.second);
  }
  return markers.empty() ? 0 : std::min(cmax - cmin, rmax - rmin) + 1;
}

// Plane fit a + b·dx + c·dy of the background around a dot, from the ring outside it.
struct Background {
  double a = 0, b = 0, c = 0;
  double at(double dx, double dy) const { return a + b * dx + c * dy; }
};

// Darkness-weighted centroid of the dot around `c0`; nullopt when saturated, without contrast, or
// without background to fit.
std::optional<Eigen::Vector2d> refineCentre(const cv::Mat& img, const cv::Mat& labels, const Blob& blob,
                                            const Eigen::Vector2d& c0, double pitch, const PlateDetectionParams& p) {
  const double r_blob = 0.5 * std::max(blob.box.width, blob.box.height);
  const double r_ring = r_blob + 2.0;
  const double R = std::min(0.65 * pitch, std::max(0.45 * pitch, r_ring + 2.0));
  if (R < r_ring + 1.0) return std::nullopt;
  Eigen::Vector2d c = c0;
  for (int iteration = 0; iteration < 3; ++iteration) {
    const int x0 = static_cast<int>(std::floor(c.x() - R)), x1 = static_cast<int>(std::ceil(c.x() + R));
    const int y0 = static_cast<int>(std::floor(c.y() - R)), y1 = static_cast<int>(std::ceil(c.y() + R));
    if (x0 < 0 || y0 < 0 || x1 >= img.cols || y1 >= img.rows) return std::nullopt;
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    int ring = 0, darkest = 255;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double dx = x - c.x(), dy = y - c.y();
        const double d = std::hypot(dx, dy);
        if (d > R) continue;
        const int label = labels.at<int>(y, x);
        if (label != 0 && label != blob.label) continue;
        const int v = img.at<std::uint8_t>(y, x);
        if (v >= p.saturation_grey) return std::nullopt;
        darkest = std::min(darkest, v);
        if (d < r_ring) continue;
        const Eigen::Vector3d f(1.0, dx, dy);
        A += f * f.transpose();
        rhs += f * v;
        ++ring;
      }
    if (ring < 12) return std::nullopt;
    const Eigen::Vector3d abc = A.ldlt().solve(rhs);
    const Background bg{abc[0], abc[1], abc[2]};
    if (!(bg.a - darkest > kMinContrast)) return std::nullopt;
    double sw = 0.0;
    Eigen::Vector2d sx = Eigen::Vector2d::Zero();
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double dx = x - c.x(), dy = y - c.y();
        if (std::hypot(dx, dy) > R) continue;
        const int label = labels.at<int>(y, x);
        if (label != 0 && label != blob.label) continue;
        const double level = bg.at(dx, dy);
        if (!(level > 1.0)) return std::nullopt;
        const double w = 1.0 - img.at<std::uint8_t>(y, x) / level;
        sw += w;
        sx += w * Eigen::Vector2d(x, y);
      }
    if (!(sw > 0.0)) return std::nullopt;
    const Eigen::Vector2d next = sx / sw;
    const double moved = (next - c).norm();
    c = next;
    if (moved < 1e-3) break;
  }
  return c;
}

// The centroid of a disc's image minus the image of its centre, under H (plate metres → pixels).
Eigen::Vector2d perspectiveShift(const Eigen::Matrix3d& H, const Eigen::Vector3d& centre, double radius) {
  std::array<Eigen::Vector2d, kCircleSamples> rim;
  for (int k = 0; k < kCircleSamples; ++k) {
    const double a = 2.0 * std::numbers::pi * k / kCircleSamples;
    rim[static_cast<std::size_t>(k)] = internal::applyHomography(
        H, Eigen::Vector2d(centre.x() + radius * std::cos(a), centre.y() + radius * std::sin(a)));
  }
  double area = 0.0;
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (int k = 0; k < kCircleSamples; ++k) {
    const Eigen::Vector2d& p = rim[static_cast<std::size_t>(k)];
    const Eigen::Vector2d& q = rim[static_cast<std::size_t>((k + 1) % kCircleSamples)];
    const double w = cross2(p, q);
    area += w;
    m += w * (p + q);
  }
  const Eigen::Vector2d centroid = m / (3.0 * area);
  return centroid - internal::applyHomography(H, centre.head<2>());
}

void checkDetectionInputs(const GreyImage& image, const DotPlate& plate, const PlateDetectionParams& p) {
  validatePlate(plate);
  if (plate.code.empty())
    throw Error("plate detection: the plate has no 'code', so its dots cannot be told apart in an image");
  if (image.width <= 0 || image.height <= 0 ||
      image.pixels.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height))
    throw Error(fmt::format("plate detection: image {} × {} with {} pixels is empty or inconsistent", image.width,
                            image.height, image.pixels.size()));
  if (p.threshold_block_px < 3 || p.threshold_block_px % 2 == 0)
    throw Error(fmt::format("plate detection: threshold_block_px {} must be odd and ≥ 3", p.threshold_block_px));
  if (!(p.grid_tolerance > 0.0 && p.grid_tolerance < 0.5) || !(p.max_grid_residual_px > 0.0) ||
      !(p.min_seen_fraction >= 0.0 && p.min_seen_fraction <= 1.0))
    throw Error(
        "plate detection: grid_tolerance must lie in (0, 0.5), max_grid_residual_px > 0, "
        "min_seen_fraction in [0, 1]");
}

PlateDetection rejected(PlateRejection why, std::string message, int num_blobs) {
  PlateDetection d;
  d.rejection = why;
  d.message = std::move(message);
  d.num_blobs = num_blobs;
  return d;
}

// Plate (x, y, 0) of the dot in row r, column c.
Eigen::Vector3d dotAt(const DotPlate& plate, int r, int c) {
  return {(c - 0.5 * (plate.cols - 1)) * plate.spacing_m, (r - 0.5 * (plate.rows - 1)) * plate.spacing_m, 0.0};
}

double latticeDet(const Grid& g) {
  const Eigen::Vector2d p = internal::applyHomography(g.H, Eigen::Vector2d::Zero());
  return cross2(internal::applyHomography(g.H, Eigen::Vector2d(1, 0)) - p,
                internal::applyHomography(g.H, Eigen::Vector2d(0, 1)) - p);
}

// A grid read as the plate: its markers and how well each placement fits.
struct Read {
  const Grid* grid = nullptr;
  std::map<Node, bool> markers;
  Identity id;
  bool front_ok = false;   // identified, seen from the front
  bool mirror_ok = false;  // identified only mirrored
};

Read readGrid(const std::vector<Blob>& blobs, const Grid& g, const DotPlate& plate) {
  Read r;
  r.grid = &g;
  r.markers = readMarkers(blobs, g, plate);
  r.id = identify(r.markers, plate, latticeDet(g));
  const int allowed = allowedScore(r.markers.size());
  // Enough evidence to read a code at all: both kinds of dot, over a block, not a strip.
  const auto n_markers = std::count_if(r.markers.begin(), r.markers.end(), [](const auto& m) { return m.second; });
  const bool readable = n_markers >= kMinEachKind && static_cast<long>(r.markers.size()) - n_markers >= kMinEachKind &&
                        spanOf(r.markers, r.id.best_front.transform) >= kMinSpan;
  r.front_ok = readable && r.id.best_front.score <= allowed &&
               r.id.second_front.score >= r.id.best_front.score + kMinIdentityMargin &&
               r.id.best_mirror.score >= r.id.best_front.score + kMinIdentityMargin;
  r.mirror_ok = readable && !r.front_ok && r.id.best_mirror.score <= allowed &&
                r.id.best_front.score >= r.id.best_mirror.score + kMinIdentityMargin;
  return r;
}

// The rejection when the reads (largest grid first) are not one plate seen from the front; kNone when
// the first one is.
PlateDetection notThePlate(const std::vector<Read>& reads) {
  const auto n_plates =
      std::count_if(reads.begin(), reads.end(), [](const Read& r) { return r.front_ok || r.mirror_ok; });
  if (n_plates > 1)
    return rejected(PlateRejection::kSeveralPlates,
                    fmt::format("several plates: {} grids of {} and {} dots carry the plate's code", n_plates,
                                reads[0].grid->blob_at.size(), reads[1].grid->blob_at.size()),
                    0);
  const Read& read = reads.front();
  if (read.mirror_ok)
    return rejected(PlateRejection::kMirrored,
                    fmt::format("mirrored plate: the code matches only mirrored ({} of {} dots off; seen from behind, "
                                "printed mirrored, or the image flipped)",
                                read.id.best_mirror.score, read.grid->blob_at.size()),
                    0);
  if (!read.front_ok)
    return rejected(
        PlateRejection::kNotIdentified,
        fmt::format("not identified: the code of {} dots matches no position of the plate uniquely (best {} "
                    "off, next {} off, mirrored {} off)",
                    read.grid->blob_at.size(), read.id.best_front.score, read.id.second_front.score,
                    read.id.best_mirror.score),
        0);
  PlateDetection ok;
  ok.rejection = PlateRejection::kNone;
  return ok;
}

// Sub-pixel centres of the read's dots that lie on the plate, in plate order.
PlateDetection centreDots(const cv::Mat& img, const cv::Mat& labels, const std::vector<Blob>& blobs, const Read& read,
                          const DotPlate& plate, const PlateDetectionParams& params) {
  const std::size_t n_dots = static_cast<std::size_t>(plate.rows * plate.cols);
  const Placement& pl = read.id.best_front;
  PlateDetection d;
  d.dots_px.assign(n_dots, Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN()));
  d.seen.assign(n_dots, false);
  d.code_mismatches = pl.mismatches;
  d.identity_margin = std::min(read.id.second_front.score, read.id.best_mirror.score) - pl.score;
  for (const auto& [node, is_marker] : read.markers) {
    const Node p = applyTransform(pl.transform, node);
    const int c = p.first + pl.c0, r = p.second + pl.r0;
    const Blob& blob = blobs[static_cast<std::size_t>(read.grid->blob_at.at(node))];
    const auto centre = c < 0 || c >= plate.cols || r < 0 || r >= plate.rows
                            ? std::nullopt
                            : refineCentre(img, labels, blob, blob.c, localPitch(read.grid->H, node), params);
    if (!centre) {
      ++d.num_dropped;
      continue;
    }
    const auto k = static_cast<std::size_t>(r * plate.cols + c);
    d.dots_px[k] = *centre;
    d.seen[k] = true;
  }
  return d;
}

// Fits d.H_image_plate to the seen dots; false with fewer than kMinSeenDots.
bool fitPlateHomography(const DotPlate& plate, PlateDetection& d) {
  std::vector<Eigen::Vector2d> src, dst;
  for (std::size_t k = 0; k < d.seen.size(); ++k)
    if (d.seen[k]) {
      src.push_back(dotAt(plate, static_cast<int>(k) / plate.cols, static_cast<int>(k) % plate.cols).head<2>());
      dst.push_back(d.dots_px[k]);
    }
  if (src.size() < kMinSeenDots) return false;
  d.H_image_plate = internal::fitHomography(src, dst);
  return true;
}

// Each disc's perspective shift removed, then dots off the plate's homography dropped; num_seen and
// grid_rms_px set.
void removePerspectiveShift(const DotPlate& plate, const PlateDetectionParams& params, PlateDetection& d) {
  auto residual = [&](std::size_t k) {
    const Eigen::Vector3d q = dotAt(plate, static_cast<int>(k) / plate.cols, static_cast<int>(k) % plate.cols);
    return (internal::applyHomography(d.H_image_plate, q.head<2>()) - d.dots_px[k]).norm();
  };
  if (fitPlateHomography(plate, d)) {
    for (std::size_t k = 0; k < d.seen.size(); ++k) {
      if (!d.seen[k]) continue;
      const int r = static_cast<int>(k) / plate.cols, c = static_cast<int>(k) % plate.cols;
      const bool marker = plate.code[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)] == 'O';
      d.dots_px[k] -= perspectiveShift(d.H_image_plate, dotAt(plate, r, c),
                                       0.5 * (marker ? plate.marker_diameter_m : plate.dot_diameter_m));
    }
    for (int pass = 0; pass < 2 && fitPlateHomography(plate, d); ++pass)
      for (std::size_t k = 0; k < d.seen.size(); ++k)
        if (d.seen[k] && residual(k) > params.max_grid_residual_px) {
          d.seen[k] = false;
          d.dots_px[k].setConstant(std::numeric_limits<double>::quiet_NaN());
          ++d.num_dropped;
        }
  }
  double ss = 0.0;
  d.num_seen = 0;
  for (std::size_t k = 0; k < d.seen.size(); ++k)
    if (d.seen[k]) ss += residual(k) * residual(k), ++d.num_seen;
  d.grid_rms_px = d.num_seen > 0 ? std::sqrt(ss / d.num_seen) : 0.0;
}

}  // namespace

const char* rejectionName(PlateRejection r) {
  switch (r) {
    case PlateRejection::kNone:
      return "none";
    case PlateRejection::kNoPlate:
      return "no plate";
    case PlateRejection::kTooFewDots:
      return "too few dots";
    case PlateRejection::kNotIdentified:
      return "not identified";
    case PlateRejection::kMirrored:
      return "mirrored plate";
    case PlateRejection::kSeveralPlates:
      return "several plates";
  }
  return "unknown";
}

PlateDetection detectPlate(const GreyImage& image, const DotPlate& plate, const PlateDetectionParams& params) {
  checkDetectionInputs(image, plate, params);
  const cv::Mat img(image.height, image.width, CV_8U, const_cast<std::uint8_t*>(image.pixels.data()));
  cv::Mat labels;
  const std::vector<Blob> blobs = findBlobs(img, params, labels);
  const int n_blobs = static_cast<int>(blobs.size());
  const std::size_t n_dots = static_cast<std::size_t>(plate.rows * plate.cols);
  const std::size_t min_seen = std::max<std::size_t>(
      kMinSeenDots, static_cast<std::size_t>(std::ceil(params.min_seen_fraction * static_cast<double>(n_dots))));
  const std::vector<Grid> grids = findGrids(blobs, params, plate.rows + plate.cols);
  if (grids.empty())
    return rejected(PlateRejection::kNoPlate,
                    fmt::format("no plate: {} dot-like blobs, no grid of {} or more among them", n_blobs, kMinSeenDots),
                    n_blobs);
  std::vector<Read> reads;
  for (const Grid& g : grids)
    if (g.blob_at.size() >= min_seen) reads.push_back(readGrid(blobs, g, plate));
  if (reads.empty())
    return rejected(PlateRejection::kTooFewDots,
                    fmt::format("too few dots: the largest grid has {} dots, {} needed ({:.0f} % of the plate's {})",
                                grids.front().blob_at.size(), min_seen, 100.0 * params.min_seen_fraction, n_dots),
                    n_blobs);
  if (auto why = notThePlate(reads); why.rejection != PlateRejection::kNone) {
    why.num_blobs = n_blobs;
    return why;
  }
  PlateDetection d = centreDots(img, labels, blobs, reads.front(), plate, params);
  d.num_blobs = n_blobs;
  removePerspectiveShift(plate, params, d);
  if (static_cast<std::size_t>(d.num_seen) < min_seen) {
    PlateDetection r = rejected(PlateRejection::kTooFewDots,
                                fmt::format("too few dots: {} of the plate's {} kept ({} dropped: saturated, without "
                                            "contrast or off the grid), {} needed",
                                            d.num_seen, n_dots, d.num_dropped, min_seen),
                                n_blobs);
    r.num_dropped = d.num_dropped;
    return r;
  }
  d.rejection = PlateRejection::kNone;
  return d;
}

GreyImage loadGreyPng(const std::filesystem::path& path) {
  GreyImage g;
  const std::vector<std::uint8_t> rgb = io::readPngRgb(path, g.width, g.height, 8);
  g.pixels.resize(rgb.size() / 3);
  for (std::size_t k = 0; k < g.pixels.size(); ++k)
    g.pixels[k] = static_cast<std::uint8_t>((rgb[3 * k] + rgb[3 * k + 1] + rgb[3 * k + 2] + 1) / 3);
  return g;
}

void saveGreyPng(const GreyImage& image, const std::filesystem::path& path) {
  std::vector<std::uint8_t> rgb(3 * image.pixels.size());
  for (std::size_t k = 0; k < image.pixels.size(); ++k) rgb[3 * k] = rgb[3 * k + 1] = rgb[3 * k + 2] = image.pixels[k];
  io::writePngRgb(path, image.width, image.height, rgb);
}

std::vector<std::uint8_t> drawDetection(const GreyImage& image, const PlateDetection& detection,
                                        const DotPlate& plate) {
  const cv::Mat grey(image.height, image.width, CV_8U, const_cast<std::uint8_t*>(image.pixels.data()));
  cv::Mat rgb;
  cv::cvtColor(grey, rgb, cv::COLOR_GRAY2RGB);
  const cv::Scalar plain(40, 220, 40), marker(40, 160, 255), origin(255, 60, 60);
  for (std::size_t k = 0; k < detection.seen.size(); ++k) {
    if (!detection.seen[k]) continue;
    const int r = static_cast<int>(k) / plate.cols, c = static_cast<int>(k) % plate.cols;
    const bool is_marker =
        !plate.code.empty() && plate.code[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)] == 'O';
    const cv::Point p(static_cast<int>(std::lround(detection.dots_px[k].x())),
                      static_cast<int>(std::lround(detection.dots_px[k].y())));
    cv::circle(rgb, p, is_marker ? 6 : 4, k == 0 ? origin : (is_marker ? marker : plain), 1, cv::LINE_AA);
  }
  if (detection.ok()) {
    // The plate's x axis from dot 0 along row 0.
    const Eigen::Vector2d a = internal::applyHomography(detection.H_image_plate, dotAt(plate, 0, 0).head<2>());
    const Eigen::Vector2d b = internal::applyHomography(detection.H_image_plate, dotAt(plate, 0, 1).head<2>());
    cv::arrowedLine(rgb, cv::Point2d(a.x(), a.y()), cv::Point2d(b.x(), b.y()), origin, 1, cv::LINE_AA);
  }
  return std::vector<std::uint8_t>(rgb.data, rgb.data + rgb.total() * 3);
}

}  // namespace facet::calib
