// Planar segmentation on the image grid: cell-wise plane fits, region growing over cells, merging of
// regions by their joint fit, per-pixel refinement at region borders, connected components.
// Written here rather than taken from PCL because it is measured to be far faster than
// IntegralImageNormalEstimation + OrganizedMultiPlaneSegmentation (bench/bench_recon, docs/reconstruction.md).
#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/worker.hpp"
#include "facet/core/error.hpp"
#include "recon/internal.hpp"

namespace facet::recon::internal {

PlaneFit fitPlane(const PlaneSums& sums) {
  PlaneFit fit;
  if (sums.n < 3 || !(sums.w > 0)) return fit;
  const Eigen::Vector3d mu = sums.sw / sums.w;
  const Eigen::Matrix3d cov = sums.ssw / sums.w - mu * mu.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.computeDirect(cov);
  Eigen::Vector3d n = es.eigenvectors().col(0).normalized();
  if (!n.allFinite()) return fit;
  if (n.dot(mu) > 0) n = -n;  // towards the camera at the origin
  fit.normal = n;
  fit.centroid = sums.s / sums.n;
  fit.offset_m = n.dot(mu);
  fit.normalised_mse = std::max(0.0, es.eigenvalues()[0]) * sums.w / sums.n;
  // Plain mean squared distance to this plane from the unweighted sums.
  const double d = fit.offset_m;
  const double mse = (n.dot(sums.ss * n) - 2.0 * d * n.dot(sums.s) + sums.n * d * d) / sums.n;
  fit.rms_m = std::sqrt(std::max(0.0, mse));
  const double spread = std::max(es.eigenvalues()[1], 1e-18) * sums.w;  // Σ w (x_short)² about the centroid
  fit.normal_sigma_rad = std::sqrt(std::max(1.0, fit.normalised_mse) / spread);
  fit.ok = true;
  return fit;
}

double normalisedMseTo(const PlaneSums& sums, const Eigen::Vector3d& n, double offset_m) {
  if (!(sums.n > 0)) return 0.0;
  const double m = n.dot(sums.ssw * n) - 2.0 * offset_m * n.dot(sums.sw) + sums.w * offset_m * offset_m;
  return std::max(0.0, m) / sums.n;
}

namespace {

struct UnionFind {
  std::vector<std::int32_t> parent;
  std::int32_t make() {
    parent.push_back(static_cast<std::int32_t>(parent.size()));
    return parent.back();
  }
  std::int32_t find(std::int32_t x) {
    while (parent[static_cast<std::size_t>(x)] != x) {
      parent[static_cast<std::size_t>(x)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
      x = parent[static_cast<std::size_t>(x)];
    }
    return x;
  }
  void unite(std::int32_t a, std::int32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  }
};

// Raw moments in plain doubles (the per-pixel hot loop): [0] unweighted, [1] weighted by 1/σ².
struct Moments {
  double m[2][10] = {};
  void add(int k, double w, double x, double y, double z) {
    double* a = m[k];
    a[0] += w;
    a[1] += w * x;
    a[2] += w * y;
    a[3] += w * z;
    a[4] += w * x * x;
    a[5] += w * x * y;
    a[6] += w * x * z;
    a[7] += w * y * y;
    a[8] += w * y * z;
    a[9] += w * z * z;
  }
  PlaneSums sums() const {
    PlaneSums s;
    s.n = m[0][0];
    s.s = {m[0][1], m[0][2], m[0][3]};
    s.ss << m[0][4], m[0][5], m[0][6], m[0][5], m[0][7], m[0][8], m[0][6], m[0][8], m[0][9];
    s.w = m[1][0];
    s.sw = {m[1][1], m[1][2], m[1][3]};
    s.ssw << m[1][4], m[1][5], m[1][6], m[1][5], m[1][7], m[1][8], m[1][6], m[1][8], m[1][9];
    return s;
  }
};

struct Cell {
  PlaneSums sums;
  PlaneFit fit;
  int capacity = 0;  // pixels in the cell
  bool planar = false;
  double sigma = 0.0;
  std::int32_t region = -1;
};

// A cell is fitted only when it holds at least this many points (and cell_valid_fraction of its pixels).
constexpr int kCellMinPoints = 4;
// A growing region refits its plane each time it has grown by a quarter (at least kRefitMinCells cells).
constexpr int kRefitGrowthDivisor = 4;
constexpr int kRefitMinCells = 2;
// Holes a row bridge spans make a grid (and are bridged) from this share of the measured pixels on:
// 32-35 % on the APC frames, at most 1 % on the other real clouds and the simulation.
constexpr double kBridgedGridShare = 0.1;
// Merging stops after this many rounds even if regions still merge.
constexpr int kMergeRoundsMax = 64;
// Components below min_segment_px are counted as dropped from this size on; smaller ones are specks of
// noise, left out silently.
constexpr std::uint64_t kDroppedSegmentMinPx = 16;

// The image cut into cells of C × C pixels (the last row and column may be smaller).
struct CellGrid {
  int W = 0, H = 0, C = 0;  // image width and height, cell size (pixels)
  int ncx = 0, ncy = 0;     // cells across and down
  std::vector<Cell> cells;

  CellGrid(int width, int height, int cell_px)
      : W(width),
        H(height),
        C(cell_px),
        ncx((W + C - 1) / C),
        ncy((H + C - 1) / C),
        cells(static_cast<std::size_t>(ncx) * static_cast<std::size_t>(ncy)) {}
  Cell& at(int cx, int cy) {
    return cells[static_cast<std::size_t>(cy) * static_cast<std::size_t>(ncx) + static_cast<std::size_t>(cx)];
  }
  const Cell& at(int cx, int cy) const {
    return cells[static_cast<std::size_t>(cy) * static_cast<std::size_t>(ncx) + static_cast<std::size_t>(cx)];
  }
  bool inside(int cx, int cy) const { return cx >= 0 && cy >= 0 && cx < ncx && cy < ncy; }
  std::size_t pix(int u, int v) const {
    return static_cast<std::size_t>(v) * static_cast<std::size_t>(W) + static_cast<std::size_t>(u);
  }
  int uEnd(int cx) const { return std::min(W, (cx + 1) * C); }  // one past the cell's last column
  int vEnd(int cy) const { return std::min(H, (cy + 1) * C); }  // one past the cell's last row
};

// f(cx, cy) for every cell, the upper and the lower half of the cell rows on two threads (for steps
// whose cells write only their own data).
template <typename F>
void forEachCellInTwo(const CellGrid& g, F&& f) {
  core::splitInTwo([&](int half) {
    const int mid = g.ncy / 2;
    for (int cy = half == 0 ? 0 : mid; cy < (half == 0 ? mid : g.ncy); ++cy) {
      for (int cx = 0; cx < g.ncx; ++cx) f(cx, cy);
    }
  });
}

// Regions of cells, by region index: their sums, cell counts and plane fits (fits set for merging).
struct Regions {
  std::vector<PlaneSums> sums;
  std::vector<int> cells;
  std::vector<PlaneFit> fit;
};

// Holes a bridge spans: runs of at most `max_px` pixels without depth, along a row (first) and then a
// column, with a measured pixel (or one bridged by the row pass) at both ends. The row pass first, so
// that the pixel where a hole row crosses a hole column is spanned by the column pass. 1 = bridged.
std::vector<std::uint8_t> bridgedHoles(const OrganizedCloud& cloud, int max_px) {
  const int W = cloud.width, H = cloud.height;
  std::vector<std::uint8_t> state(cloud.points.size(), 0);  // 0 hole, 1 bridged, 2 measured
  for (std::size_t i = 0; i < state.size(); ++i) state[i] = OrganizedCloud::valid(cloud.points[i]) ? 2 : 0;
  if (max_px <= 0) {
    std::fill(state.begin(), state.end(), 0);
    return state;
  }
  // Rows, then columns: the column pass walks the image row by row (contiguous), with each column's
  // last position with a value (measured or bridged) kept; the same fills as a walk down each column.
  for (int v = 0; v < H; ++v) {
    std::uint8_t* row = &state[static_cast<std::size_t>(v) * static_cast<std::size_t>(W)];
    int last = -1;
    for (int u = 0; u < W; ++u) {
      if (row[u] == 0) continue;
      if (last >= 0 && u - last > 1 && u - last - 1 <= max_px) std::fill(row + last + 1, row + u, std::uint8_t{1});
      last = u;
    }
  }
  std::vector<int> last(static_cast<std::size_t>(W), -1);
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      if (state[static_cast<std::size_t>(v) * static_cast<std::size_t>(W) + static_cast<std::size_t>(u)] == 0) continue;
      const int l = last[static_cast<std::size_t>(u)];
      if (l >= 0 && v - l > 1 && v - l - 1 <= max_px) {
        for (int h = l + 1; h < v; ++h)
          state[static_cast<std::size_t>(h) * static_cast<std::size_t>(W) + static_cast<std::size_t>(u)] = 1;
      }
      last[static_cast<std::size_t>(u)] = v;
    }
  }
  for (std::uint8_t& s : state) s = s == 1 ? 1 : 0;
  return state;
}

// Labels for bridged holes: a run of unlabelled pixels without depth, of at most `max_px` along a row
// (first) or a column, between two pixels of the same label, takes that label. The two ends lie on
// the label's plane (labelPixels put them there), so the surface is continuous across the gap.
void bridgeLabels(const OrganizedCloud& cloud, int max_px, std::vector<std::int32_t>& labels) {
  if (max_px <= 0) return;
  const auto W = static_cast<std::size_t>(cloud.width), H = static_cast<std::size_t>(cloud.height);
  // One step of a line: `last` is the line's last labelled position with no measured unlabelled pixel
  // since (-1: none); at(k) the label at position k.
  const auto step = [&](std::size_t i, int k, int& last, auto&& at) {
    const std::int32_t lab = labels[i];
    if (lab < 0) {
      if (OrganizedCloud::valid(cloud.points[i])) last = -1;  // measured off every plane: no bridge
      return;
    }
    if (last >= 0 && k - last > 1 && k - last - 1 <= max_px && at(last) == lab) {
      for (int h = last + 1; h < k; ++h) at(h) = lab;
    }
    last = k;
  };
  for (std::size_t v = 0; v < H; ++v) {  // rows
    std::int32_t* row = &labels[v * W];
    int last = -1;
    for (std::size_t u = 0; u < W; ++u)
      step(v * W + u, static_cast<int>(u), last, [&](int k) -> std::int32_t& { return row[k]; });
  }
  // Columns, walked row by row (contiguous) with each column's state kept: the same fills as a walk
  // down each column.
  std::vector<int> last(W, -1);
  for (std::size_t v = 0; v < H; ++v) {
    for (std::size_t u = 0; u < W; ++u) {
      step(v * W + u, static_cast<int>(v), last[u],
           [&](int k) -> std::int32_t& { return labels[static_cast<std::size_t>(k) * W + u]; });
    }
  }
}

// The parameters with bridging only where the holes form a grid (depth registered into another
// camera): holes a row bridge spans make at least kBridgedGridShare of the measured pixels. A sensor's own
// scattered dropouts (at most 1 % on the Kinect, stereo, SR300 and simulated clouds) are left to the
// plain rules, as before bridging existed.
SegmentationParams bridgingFor(const OrganizedCloud& cloud, SegmentationParams p) {
  if (p.bridge_gap_px <= 0) return p;
  // One contiguous pass: the holes a row bridge spans (a grid's hole columns), and the measured pixels.
  const int W = cloud.width, H = cloud.height;
  std::size_t bridgeable = 0, measured = 0;
  for (int v = 0; v < H; ++v) {
    const Eigen::Vector3f* row = &cloud.points[static_cast<std::size_t>(v) * static_cast<std::size_t>(W)];
    int last = -1;
    for (int u = 0; u < W; ++u) {
      if (!(row[u].z() == row[u].z())) continue;  // NaN: no depth
      ++measured;
      if (last >= 0 && u - last > 1 && u - last - 1 <= p.bridge_gap_px)
        bridgeable += static_cast<std::size_t>(u - last - 1);
      last = u;
    }
  }
  if (static_cast<double>(bridgeable) < kBridgedGridShare * static_cast<double>(measured)) p.bridge_gap_px = 0;
  return p;
}

// Step 1 for one cell: plain sums (double: plane fits from raw moments lose digits in float), then the
// weighted sums and the cell's plane where it holds enough points.
void fitCell(const OrganizedCloud& cloud, const SegmentationParams& p, const std::vector<std::uint8_t>& bridged, int cx,
             int cy, CellGrid& g) {
  const int C = g.C;
  Cell& cell = g.at(cx, cy);
  const int u1 = g.uEnd(cx), v1 = g.vEnd(cy);
  cell.capacity = (u1 - cx * C) * (v1 - cy * C);
  double n = 0, sx = 0, sy = 0, sz = 0, sxx = 0, sxy = 0, sxz = 0, syy = 0, syz = 0, szz = 0;
  int holes_bridged = 0;
  for (int v = cy * C; v < v1; ++v) {
    const Eigen::Vector3f* row = &cloud.points[g.pix(0, v)];
    const std::uint8_t* brow = bridged.empty() ? nullptr : &bridged[g.pix(0, v)];
    for (int u = cx * C; u < u1; ++u) {
      const Eigen::Vector3f& q = row[u];
      if (!(q.z() == q.z())) {  // NaN
        holes_bridged += brow != nullptr ? brow[u] : 0;
        continue;
      }
      const double x = q.x(), y = q.y(), z = q.z();
      n += 1;
      sx += x;
      sy += y;
      sz += z;
      sxx += x * x;
      sxy += x * y;
      sxz += x * z;
      syy += y * y;
      syz += y * z;
      szz += z * z;
    }
  }
  PlaneSums& s = cell.sums;
  s.n = n;
  s.s = {sx, sy, sz};
  s.ss << sxx, sxy, sxz, sxy, syy, syz, sxz, syz, szz;
  // Bridged holes count neither way: the cell's valid share is of the pixels a surface could fill.
  if (n < p.cell_valid_fraction * (cell.capacity - holes_bridged) || n < kCellMinPoints) return;
  cell.sigma = sigmaAt(p, sz / n);
  const double w = 1.0 / (cell.sigma * cell.sigma);
  s.w = w * n;
  s.sw = w * s.s;
  s.ssw = w * s.ss;
  cell.fit = fitPlane(s);
  cell.planar = cell.fit.ok && cell.fit.rms_m <= p.cell_rms_max_sigma * cell.sigma;
}

// Step 1: every cell fitted, on two threads.
void fitCells(const OrganizedCloud& cloud, const SegmentationParams& p, CellGrid& g) {
  const std::vector<std::uint8_t> bridged =
      p.bridge_gap_px > 0 ? bridgedHoles(cloud, p.bridge_gap_px) : std::vector<std::uint8_t>{};  // empty: none
  forEachCellInTwo(g, [&](int cx, int cy) { fitCell(cloud, p, bridged, cx, cy, g); });
}

// Planar cells, best-fitting (smallest RMS in units of σ) first: the seeds of region growing.
std::vector<std::int32_t> seedOrder(const CellGrid& g) {
  const std::vector<Cell>& cells = g.cells;
  std::vector<std::int32_t> order;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    if (cells[i].planar) order.push_back(static_cast<std::int32_t>(i));
  }
  std::sort(order.begin(), order.end(), [&](std::int32_t a, std::int32_t b) {
    return cells[static_cast<std::size_t>(a)].fit.rms_m / cells[static_cast<std::size_t>(a)].sigma <
           cells[static_cast<std::size_t>(b)].fit.rms_m / cells[static_cast<std::size_t>(b)].sigma;
  });
  return order;
}

// Step 2: region growing over planar cells, best-fitting seeds first; a neighbour joins when its
// normal and centroid agree with the region's plane, which is refitted as the region grows.
Regions growRegions(const SegmentationParams& p, CellGrid& g) {
  const double cos_grow = std::cos(p.grow_angle_max_rad);
  Regions regions;
  std::vector<std::int32_t> queue;
  for (std::int32_t seed : seedOrder(g)) {
    Cell& seed_cell = g.cells[static_cast<std::size_t>(seed)];
    if (seed_cell.region >= 0) continue;
    const auto r = static_cast<std::int32_t>(regions.sums.size());
    PlaneSums sums = seed_cell.sums;
    PlaneFit fit = seed_cell.fit;
    seed_cell.region = r;
    int count = 1, next_refit = kRefitMinCells;
    queue.assign(1, seed);
    for (std::size_t qi = 0; qi < queue.size(); ++qi) {
      const int ci = queue[qi];
      const int cx = ci % g.ncx, cy = ci / g.ncx;
      const int nbx[4] = {cx - 1, cx + 1, cx, cx}, nby[4] = {cy, cy, cy - 1, cy + 1};
      for (int k = 0; k < 4; ++k) {
        if (!g.inside(nbx[k], nby[k])) continue;
        Cell& nb = g.at(nbx[k], nby[k]);
        if (!nb.planar || nb.region >= 0) continue;
        if (nb.fit.normal.dot(fit.normal) < cos_grow) continue;
        if (std::abs(fit.normal.dot(nb.fit.centroid) - fit.offset_m) > p.grow_dist_max_sigma * nb.sigma) continue;
        nb.region = r;
        sums.add(nb.sums);
        queue.push_back(nby[k] * g.ncx + nbx[k]);
        if (++count >= next_refit) {
          fit = fitPlane(sums);
          next_refit = count + std::max(kRefitMinCells, count / kRefitGrowthDivisor);
        }
      }
    }
    regions.sums.push_back(sums);
    regions.cells.push_back(count);
  }
  return regions;
}

// Neighbouring region pairs (by cell, right and down up to 1 + merge_gap_cells cells; diagonal gaps
// are rare and reached through other cells), sorted, each once.
std::vector<std::pair<std::int32_t, std::int32_t>> neighbourPairs(const SegmentationParams& p, const CellGrid& g,
                                                                  const Regions& regions) {
  const int reach = 1 + std::max(0, p.merge_gap_cells);
  std::vector<std::pair<std::int32_t, std::int32_t>> pairs;
  for (int cy = 0; cy < g.ncy; ++cy) {
    for (int cx = 0; cx < g.ncx; ++cx) {
      const std::int32_t ra = g.at(cx, cy).region;
      if (ra < 0) continue;
      for (int k = 0; k < 2; ++k) {
        for (int step = 1; step <= reach; ++step) {
          const int bx = cx + (k == 0 ? step : 0), by = cy + (k == 1 ? step : 0);
          if (bx >= g.ncx || by >= g.ncy) break;
          const std::int32_t rb = g.at(bx, by).region;
          if (rb == ra) break;
          if (rb >= 0) {
            pairs.emplace_back(std::min(ra, rb), std::max(ra, rb));
            // The first region met on this line is the neighbour, unless it is a speck too small to be
            // a plane (a seam of odd cells between two halves of one surface): then look past it.
            if (regions.cells[static_cast<std::size_t>(rb)] >= p.min_region_cells) break;
          }
        }
      }
    }
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  return pairs;
}

// The merge test of two regions (see step 3); on success `mse` is the joint fit's normalised MSE.
bool mergeable(const SegmentationParams& p, const Regions& regions, std::int32_t a, std::int32_t b, double& mse) {
  const double cos_cap = std::cos(p.merge_angle_cap_rad);
  const double mse_max = p.merge_rms_max_sigma * p.merge_rms_max_sigma;
  const PlaneFit& fa = regions.fit[static_cast<std::size_t>(a)];
  const PlaneFit& fb = regions.fit[static_cast<std::size_t>(b)];
  if (!fa.ok || !fb.ok) return false;
  const double cosab = fa.normal.dot(fb.normal);
  if (cosab < cos_cap) return false;
  const double tol =
      std::max(p.merge_angle_max_rad, p.merge_angle_sigma_k * std::hypot(fa.normal_sigma_rad, fb.normal_sigma_rad));
  if (cosab < std::cos(std::min(tol, p.merge_angle_cap_rad))) return false;
  const PlaneSums& sa = regions.sums[static_cast<std::size_t>(a)];
  const PlaneSums& sb = regions.sums[static_cast<std::size_t>(b)];
  PlaneSums joint = sa;
  joint.add(sb);
  const PlaneFit fj = fitPlane(joint);
  if (!fj.ok || fj.normalised_mse > mse_max) return false;
  if (normalisedMseTo(sa, fj.normal, fj.offset_m) > mse_max || normalisedMseTo(sb, fj.normal, fj.offset_m) > mse_max)
    return false;
  mse = fj.normalised_mse;
  return true;
}

struct MergeCandidate {
  double mse;
  std::int32_t a, b;
};

// The pairs that pass the merge test, of regions one of which changed in the last round (the test of
// two unchanged regions gives the same answer); pairs of regions merged already are taken out.
void mergeCandidates(const SegmentationParams& p, const Regions& regions, UnionFind& uf,
                     const std::vector<char>& changed, std::vector<std::pair<std::int32_t, std::int32_t>>& pairs,
                     std::vector<MergeCandidate>& merges) {
  merges.clear();
  std::size_t kept = 0;
  for (auto [a, b] : pairs) {
    a = uf.find(a);
    b = uf.find(b);
    if (a == b) continue;  // merged already: the pair is gone
    pairs[kept++] = {a, b};
    double mse = 0.0;
    if ((changed[static_cast<std::size_t>(a)] || changed[static_cast<std::size_t>(b)]) &&
        mergeable(p, regions, a, b, mse)) {
      merges.push_back({mse, a, b});
    }
  }
  pairs.resize(kept);
}

// Merges the candidates best first; one whose region has merged in this round already is tested again
// with the grown region's fit, so a large region takes all its fitting neighbours in one round. Marks
// the grown regions in `touched`; false when nothing merged.
bool applyMerges(const SegmentationParams& p, Regions& regions, UnionFind& uf, std::vector<MergeCandidate>& merges,
                 std::vector<char>& touched) {
  std::sort(merges.begin(), merges.end(),
            [](const MergeCandidate& x, const MergeCandidate& y) { return x.mse < y.mse; });
  std::fill(touched.begin(), touched.end(), 0);
  bool any = false;
  for (const MergeCandidate& c : merges) {
    const std::int32_t a = uf.find(c.a), b = uf.find(c.b);
    if (a == b) continue;
    double mse = 0.0;
    if ((touched[static_cast<std::size_t>(a)] || touched[static_cast<std::size_t>(b)]) &&
        !mergeable(p, regions, a, b, mse)) {
      continue;
    }
    uf.unite(a, b);
    const std::int32_t root = uf.find(a), other = root == a ? b : a;
    regions.sums[static_cast<std::size_t>(root)].add(regions.sums[static_cast<std::size_t>(other)]);
    regions.cells[static_cast<std::size_t>(root)] += regions.cells[static_cast<std::size_t>(other)];
    regions.fit[static_cast<std::size_t>(root)] = fitPlane(regions.sums[static_cast<std::size_t>(root)]);
    touched[static_cast<std::size_t>(root)] = 1;
    any = true;
  }
  return any;
}

// Step 3: merge regions whose joint plane still fits (PEAC's criterion, by normalised MSE), best first,
// until nothing merges. Three departures from a plain joint-fit test, so that a noisy or far plane
// that the grid cut into a mosaic of cell-sized regions comes out whole:
// - the normals may differ by merge_angle_sigma_k standard deviations of their fits' normal
//   uncertainty (large for small regions at depth, where σ(z) is of the order of a cell), not only
//   by merge_angle_max_rad, but never by more than merge_angle_cap_rad (creases stay apart);
// - each side must fit the joint plane by itself (normalised MSE ≤ merge_rms_max_sigma²): a joint
//   mean alone lets a small region on the other side of a crease hide in a large one's average;
// - regions separated by up to merge_gap_cells cells (a line of missing or non-planar cells) are
//   candidates too; the pixel stage then decides which pixels of the gap lie on the plane.
// Each cell is left with its final region, or -1 where that has too few cells to give a plane.
void mergeRegions(const SegmentationParams& p, CellGrid& g, Regions& regions) {
  const auto nr = static_cast<std::int32_t>(regions.sums.size());
  UnionFind uf;
  for (std::int32_t r = 0; r < nr; ++r) uf.make();
  regions.fit.resize(static_cast<std::size_t>(nr));
  for (std::size_t r = 0; r < regions.fit.size(); ++r) regions.fit[r] = fitPlane(regions.sums[r]);
  // Collected once from the grown regions; merged regions are looked up through the union-find.
  std::vector<std::pair<std::int32_t, std::int32_t>> pairs = neighbourPairs(p, g, regions);
  std::vector<MergeCandidate> merges;
  std::vector<char> changed(static_cast<std::size_t>(nr), 1), touched(static_cast<std::size_t>(nr), 0);
  for (int round = 0; round < kMergeRoundsMax; ++round) {
    mergeCandidates(p, regions, uf, changed, pairs, merges);
    if (merges.empty()) break;
    if (!applyMerges(p, regions, uf, merges, touched)) break;
    changed.swap(touched);
  }
  for (Cell& c : g.cells) {
    if (c.region < 0) continue;
    const std::int32_t r = uf.find(c.region);
    c.region = regions.cells[static_cast<std::size_t>(r)] >= p.min_region_cells ? r : -1;
  }
}

// Step 4 for one cell: interior cells keep their region; border cells choose among the regions of
// their 3 × 3 cell neighbourhood the nearest plane, in units of σ(z).
void labelCell(const OrganizedCloud& cloud, const SegmentationParams& p, const CellGrid& g,
               const std::vector<PlaneFit>& rfit, int cx, int cy, std::vector<std::int32_t>& labels) {
  const int C = g.C;
  const double kmax = p.pixel_dist_max_sigma;
  const Cell& cell = g.at(cx, cy);
  std::int32_t cand[9];
  int nc = 0;
  bool interior = cell.region >= 0;
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) {
      const int bx = cx + dx, by = cy + dy;
      if (!g.inside(bx, by)) continue;
      const std::int32_t r = g.at(bx, by).region;
      if (r != cell.region) interior = false;
      if (r >= 0 && std::find(cand, cand + nc, r) == cand + nc) cand[nc++] = r;
    }
  }
  if (nc == 0) return;
  const int u1 = g.uEnd(cx), v1 = g.vEnd(cy);
  for (int v = cy * C; v < v1; ++v) {
    for (int u = cx * C; u < u1; ++u) {
      const std::size_t i = g.pix(u, v);
      const Eigen::Vector3f& q = cloud.points[i];
      if (!(q.z() == q.z())) continue;
      const Eigen::Vector3d x = q.cast<double>();
      const double lim = kmax * sigmaAt(p, x.z());
      if (interior) {
        const PlaneFit& f = rfit[static_cast<std::size_t>(cell.region)];
        if (std::abs(f.normal.dot(x) - f.offset_m) <= lim) labels[i] = cell.region;
        continue;
      }
      double best = lim;
      for (int k = 0; k < nc; ++k) {
        const PlaneFit& f = rfit[static_cast<std::size_t>(cand[k])];
        const double d = std::abs(f.normal.dot(x) - f.offset_m);
        if (d <= best) {
          best = d;
          labels[i] = cand[k];
        }
      }
    }
  }
}

// Step 4: per-pixel labels, cell by cell, on two threads.
void labelPixels(const OrganizedCloud& cloud, const SegmentationParams& p, const CellGrid& g,
                 const std::vector<PlaneFit>& rfit, std::vector<std::int32_t>& labels) {
  forEachCellInTwo(g, [&](int cx, int cy) { labelCell(cloud, p, g, rfit, cx, cy, labels); });
}

// 4-connected components of equal labels: the component (union-find root) of each pixel, -1 for none,
// and the pixels of each root.
struct Components {
  std::vector<std::int32_t> comp;
  std::vector<std::uint64_t> size;
};

// Step 5a: run-based components: rows are cut into runs of one label, runs overlapping the previous
// row's runs of the same label are united (a tenth of the union-find work of a per-pixel pass).
Components connectedComponents(const std::vector<std::int32_t>& labels, const CellGrid& g) {
  const int W = g.W, H = g.H;
  struct Span {
    int u0, u1;  // [u0, u1)
    std::int32_t label, id;
  };
  UnionFind cc;
  std::vector<Span> spans;
  std::vector<std::size_t> row_start(static_cast<std::size_t>(H) + 1, 0);
  for (int v = 0; v < H; ++v) {
    row_start[static_cast<std::size_t>(v)] = spans.size();
    const std::int32_t* row = &labels[g.pix(0, v)];
    for (int u = 0; u < W;) {
      const std::int32_t l = row[u];
      int e = u + 1;
      while (e < W && row[e] == l) ++e;
      if (l >= 0) spans.push_back({u, e, l, cc.make()});
      u = e;
    }
    if (v == 0) continue;
    std::size_t a = row_start[static_cast<std::size_t>(v) - 1];
    const std::size_t a_end = row_start[static_cast<std::size_t>(v)];
    for (std::size_t b = a_end; b < spans.size(); ++b) {
      while (a < a_end && spans[a].u1 <= spans[b].u0) ++a;
      for (std::size_t k = a; k < a_end && spans[k].u0 < spans[b].u1; ++k) {
        if (spans[k].label == spans[b].label) cc.unite(spans[k].id, spans[b].id);
      }
    }
  }
  row_start[static_cast<std::size_t>(H)] = spans.size();
  Components out;
  out.size.assign(cc.parent.size(), 0);
  out.comp.assign(labels.size(), -1);
  for (int v = 0; v < H; ++v) {
    for (std::size_t k = row_start[static_cast<std::size_t>(v)]; k < row_start[static_cast<std::size_t>(v) + 1]; ++k) {
      Span& sp = spans[k];
      sp.id = cc.find(sp.id);
      out.size[static_cast<std::size_t>(sp.id)] += static_cast<std::uint64_t>(sp.u1 - sp.u0);
      std::fill(out.comp.begin() + static_cast<std::ptrdiff_t>(g.pix(sp.u0, v)),
                out.comp.begin() + static_cast<std::ptrdiff_t>(g.pix(sp.u1 - 1, v)) + 1, sp.id);
    }
  }
  return out;
}

// Step 5b: the components large enough to be segments, largest first (ties by root); smaller ones are
// counted as dropped in `dropped_small`.
std::vector<std::int32_t> segmentRoots(const SegmentationParams& p, const Components& cc, int& dropped_small) {
  const std::vector<std::uint64_t>& size = cc.size;
  std::vector<std::int32_t> roots;
  for (std::size_t r = 0; r < size.size(); ++r) {
    if (size[r] == 0) continue;
    if (size[r] >= static_cast<std::uint64_t>(p.min_segment_px)) {
      roots.push_back(static_cast<std::int32_t>(r));
    } else if (size[r] >= kDroppedSegmentMinPx) {
      ++dropped_small;  // specks of a few pixels are noise, not dropped segments
    }
  }
  std::sort(roots.begin(), roots.end(), [&](std::int32_t a, std::int32_t b) {
    return size[static_cast<std::size_t>(a)] > size[static_cast<std::size_t>(b)] ||
           (size[static_cast<std::size_t>(a)] == size[static_cast<std::size_t>(b)] && a < b);
  });
  return roots;
}

// Step 5c: relabels the pixels by segment and fits each segment's final plane from its pixels (weights
// per cell: a division per pixel costs ~1 ms), counting its border pixels in the same pass.
std::vector<std::uint64_t> fitSegments(const OrganizedCloud& cloud, const SegmentationParams& p, const CellGrid& g,
                                       const Components& cc, const std::vector<std::int32_t>& roots,
                                       Segmentation& seg) {
  const int W = g.W, H = g.H, C = g.C;
  const std::vector<std::int32_t>& comp = cc.comp;
  std::vector<std::int32_t> index(cc.size.size(), -1);
  for (std::size_t k = 0; k < roots.size(); ++k)
    index[static_cast<std::size_t>(roots[k])] = static_cast<std::int32_t>(k);
  std::vector<double> cell_w(g.cells.size(), 0.0);
  for (std::size_t c = 0; c < g.cells.size(); ++c) {
    if (g.cells[c].sums.n > 0) {
      const double sg = sigmaAt(p, g.cells[c].sums.s.z() / g.cells[c].sums.n);
      cell_w[c] = 1.0 / (sg * sg);
    }
  }
  std::vector<Moments> moments(roots.size());
  std::vector<std::uint64_t> border(roots.size(), 0);
  for (int v = 0; v < H; ++v) {
    const double* wrow = &cell_w[static_cast<std::size_t>(v / C) * static_cast<std::size_t>(g.ncx)];
    for (int u = 0; u < W; ++u) {
      const std::size_t i = g.pix(u, v);
      const std::int32_t root = comp[i];
      const std::int32_t s = root >= 0 ? index[static_cast<std::size_t>(root)] : -1;
      seg.labels[i] = s;
      if (s < 0) continue;
      const bool edge = u == 0 || v == 0 || u == W - 1 || v == H - 1 || comp[i - 1] != root || comp[i + 1] != root ||
                        comp[i - static_cast<std::size_t>(W)] != root || comp[i + static_cast<std::size_t>(W)] != root;
      border[static_cast<std::size_t>(s)] += edge ? 1 : 0;
      const Eigen::Vector3f& q = cloud.points[i];
      if (!(q.z() == q.z())) continue;
      Moments& m = moments[static_cast<std::size_t>(s)];
      m.add(0, 1.0, q.x(), q.y(), q.z());
      m.add(1, wrow[u / C], q.x(), q.y(), q.z());
    }
  }
  seg.segments.resize(roots.size());
  for (std::size_t k = 0; k < roots.size(); ++k) {
    seg.segments[k].plane = fitPlane(moments[k].sums());
    seg.segments[k].pixels = cc.size[static_cast<std::size_t>(roots[k])];
  }
  return border;
}

// Step 6a: thin strips (many border pixels for their size) to dissolve, counted as dropped.
std::vector<char> thinStrips(const SegmentationParams& p, const std::vector<std::uint64_t>& border, Segmentation& seg) {
  std::vector<char> dissolve(seg.segments.size(), 0);
  for (std::size_t k = 0; k < seg.segments.size(); ++k) {
    const double px = static_cast<double>(seg.segments[k].pixels);
    if (px<p.strip_max_px&& static_cast<double>(border[k])> p.strip_border_fraction * px) {
      dissolve[k] = 1;
      ++seg.dropped_small;
    }
  }
  return dissolve;
}

// Step 6b: the neighbouring segments grow into the freed (valid) pixels, one pixel everywhere per step,
// each pixel going to the nearest plane among its 4 neighbours' within gap_fill_dist_max_sigma σ(z).
void growIntoFreed(const OrganizedCloud& cloud, const SegmentationParams& p, std::vector<std::size_t> freed,
                   Segmentation& seg) {
  const int W = seg.width, H = seg.height;
  std::vector<std::pair<std::size_t, std::int32_t>> taken;
  for (int step = 0; step < p.gap_fill_px && !freed.empty(); ++step) {
    taken.clear();
    std::size_t w = 0;
    for (const std::size_t i : freed) {
      const int u = static_cast<int>(i % static_cast<std::size_t>(W)),
                v = static_cast<int>(i / static_cast<std::size_t>(W));
      const Eigen::Vector3d x = cloud.points[i].cast<double>();
      double best = p.gap_fill_dist_max_sigma * sigmaAt(p, x.z());
      std::int32_t choice = -1;
      const std::int32_t nb[4] = {u > 0 ? seg.labels[i - 1] : -1, u + 1 < W ? seg.labels[i + 1] : -1,
                                  v > 0 ? seg.labels[i - static_cast<std::size_t>(W)] : -1,
                                  v + 1 < H ? seg.labels[i + static_cast<std::size_t>(W)] : -1};
      for (const std::int32_t l : nb) {
        if (l < 0) continue;
        const PlaneFit& f = seg.segments[static_cast<std::size_t>(l)].plane;
        const double d = std::abs(f.normal.dot(x) - f.offset_m);
        if (d <= best) {
          best = d;
          choice = l;
        }
      }
      if (choice >= 0) {
        taken.emplace_back(i, choice);
      } else {
        freed[w++] = i;
      }
    }
    freed.resize(w);
    if (taken.empty()) break;
    for (const auto& [i, l] : taken) seg.labels[i] = l;  // a step grows one pixel everywhere at once
  }
}

// Step 6: thin strips (a rounded edge fitted as its own plane) would keep the two faces of a crease
// apart: dissolve them, and let the neighbouring segments grow into the freed pixels. Dissolved
// segments keep an empty entry (no pixels, no face).
void dissolveStrips(const OrganizedCloud& cloud, const SegmentationParams& p, const std::vector<std::uint64_t>& border,
                    Segmentation& seg) {
  const std::vector<char> dissolve = thinStrips(p, border, seg);
  // Nothing to dissolve and no holes to bridge: the labels and pixel counts stand as they are.
  if (p.bridge_gap_px <= 0 && std::none_of(dissolve.begin(), dissolve.end(), [](char d) { return d != 0; })) return;
  std::vector<std::size_t> freed;
  for (std::size_t i = 0; i < seg.labels.size(); ++i) {
    std::int32_t& l = seg.labels[i];
    if (l >= 0 && dissolve[static_cast<std::size_t>(l)]) {
      l = -1;
      if (OrganizedCloud::valid(cloud.points[i])) freed.push_back(i);
    }
  }
  growIntoFreed(cloud, p, std::move(freed), seg);
  bridgeLabels(cloud, p.bridge_gap_px, seg.labels);  // the holes of the freed pixels, as before
  // Pixel counts after the last changes.
  for (auto& sgm : seg.segments) sgm.pixels = 0;
  for (const std::int32_t l : seg.labels) {
    if (l >= 0) ++seg.segments[static_cast<std::size_t>(l)].pixels;
  }
  for (std::size_t k = 0; k < seg.segments.size(); ++k) {
    if (dissolve[k]) seg.segments[k].plane.ok = false;
  }
}

}  // namespace

Segmentation segmentPlanes(const OrganizedCloud& cloud, const SegmentationParams& p) {
  if (p.cell_size_px < 2)
    throw Error(fmt::format("segmentation: cell_size_px must be at least 2, got {}", p.cell_size_px));
  CellGrid grid(cloud.width, cloud.height, p.cell_size_px);
  const SegmentationParams q = bridgingFor(cloud, p);
  fitCells(cloud, q, grid);
  Regions regions = growRegions(p, grid);
  mergeRegions(p, grid, regions);
  Segmentation seg;
  seg.width = cloud.width;
  seg.height = cloud.height;
  seg.labels.assign(cloud.points.size(), -1);
  labelPixels(cloud, p, grid, regions.fit, seg.labels);
  bridgeLabels(cloud, q.bridge_gap_px, seg.labels);
  const Components components = connectedComponents(seg.labels, grid);
  const std::vector<std::int32_t> roots = segmentRoots(p, components, seg.dropped_small);
  const std::vector<std::uint64_t> border = fitSegments(cloud, p, grid, components, roots, seg);
  dissolveStrips(cloud, q, border, seg);
  return seg;
}

}  // namespace facet::recon::internal
