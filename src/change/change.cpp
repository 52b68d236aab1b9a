// Reduction of the two projections into per-face evidence, η, ϕ and the sets A, V, R, O.
#include "facet/change/change.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/image_io.hpp"
#include "facet/change/params_json.hpp"
#include "core/worker.hpp"
#include "facet/brep/geometry.hpp"
#include "facet/core/error.hpp"

namespace facet::change {
namespace {

// The dense table is used while it has at most this many entries per face, plus a slack for small models.
constexpr std::size_t kDenseIdsPerFace = 4;
constexpr std::size_t kDenseIdsSlack = 1024;

// Face ID -> index. IDs are small integers in practice, so a dense table (scratch kept by the
// caller) serves the per-pixel lookups; models with sparse IDs fall back to binary search.
class FaceIndex {
 public:
  FaceIndex(const brep::BRep& model, std::vector<std::uint32_t>& table, const char* name)
      : model_(model), table_(table), name_(name) {
    brep::FaceId max_id = 0;
    for (const auto& f : model.faces()) max_id = std::max(max_id, f.id);
    dense_ = !model.faces().empty() && max_id < kDenseIdsPerFace * model.faces().size() + kDenseIdsSlack;
    if (dense_) {
      table_.assign(static_cast<std::size_t>(max_id) + 1, UINT32_MAX);
      for (std::size_t f = 0; f < model.faces().size(); ++f)
        table_[model.faces()[f].id] = static_cast<std::uint32_t>(f);
    }
  }
  std::uint32_t operator()(brep::FaceId id) const {
    std::uint32_t index = UINT32_MAX;
    if (dense_) {
      index = id < table_.size() ? table_[id] : UINT32_MAX;
    } else {
      const brep::Index i = model_.findFace(id);
      index = i == brep::kInvalid ? UINT32_MAX : static_cast<std::uint32_t>(i);
    }
    if (index == UINT32_MAX) {
      throw Error(
          fmt::format("classify: the {} projection shows face {} which the {} B-Rep does not have "
                      "(projection of another model?)",
                      name_, id, name_));
    }
    return index;
  }

 private:
  const brep::BRep& model_;
  std::vector<std::uint32_t>& table_;
  const char* name_;
  bool dense_ = false;
};

void checkPlanes(const brep::BRep& model, const char* name) {
  for (const auto& f : model.faces()) {
    if (!f.plane.normal.allFinite() || !std::isfinite(f.plane.offset_m) || !f.centroid.allFinite()) {
      throw Error(fmt::format("classify: face {} of the {} B-Rep has a NaN or infinite plane", f.id, name));
    }
  }
}

}  // namespace

namespace detail {
LazyWorker::LazyWorker() = default;
LazyWorker::~LazyWorker() = default;
LazyWorker::LazyWorker(const LazyWorker&) {}
LazyWorker& LazyWorker::operator=(const LazyWorker&) { return *this; }  // keeps its own thread
core::Worker* LazyWorker::get() {
  if (!tried_) {
    tried_ = true;
    worker_ = core::Worker::ifSecondCore();
  }
  return worker_.get();
}
}  // namespace detail

ChangeDetector::ChangeDetector(const ChangeParams& params)
    : params_(params), cos_normal_(std::cos(params.eta.normal_angle_max_rad)) {}

namespace {

constexpr double kCell_m = 0.05;

std::int64_t cellKey(std::int64_t x, std::int64_t y, std::int64_t z) {
  return ((x & 0x1FFFFF) << 42) | ((y & 0x1FFFFF) << 21) | (z & 0x1FFFFF);
}

Eigen::AlignedBox3d bounds(const brep::BRep& model, const brep::Face& f, double pad) {
  Eigen::AlignedBox3d box;
  const brep::Loop& loop = model.loops()[static_cast<std::size_t>(f.outer)];
  brep::Index h = loop.halfedge;
  for (brep::Index k = 0; k < loop.size; ++k) {
    const brep::HalfEdge& he = model.halfedges()[static_cast<std::size_t>(h)];
    box.extend(model.vertices()[static_cast<std::size_t>(he.origin)].position);
    h = he.next;
  }
  box.min().array() -= pad;
  box.max().array() += pad;
  return box;
}

template <typename F>
void forCells(const Eigen::AlignedBox3d& box, F&& visit) {
  const Eigen::Vector3d lo = (box.min() / kCell_m).array().floor();
  const Eigen::Vector3d hi = (box.max() / kCell_m).array().floor();
  for (auto x = static_cast<std::int64_t>(lo.x()); x <= static_cast<std::int64_t>(hi.x()); ++x) {
    for (auto y = static_cast<std::int64_t>(lo.y()); y <= static_cast<std::int64_t>(hi.y()); ++y) {
      for (auto z = static_cast<std::int64_t>(lo.z()); z <= static_cast<std::int64_t>(hi.z()); ++z)
        visit(cellKey(x, y, z));
    }
  }
}

}  // namespace

void ChangeDetector::buildCellIndex(const brep::BRep& world) {
  cells_.clear();
  world_radius_.resize(world.faces().size());
  stamp_.assign(world.faces().size(), 0);
  for (std::size_t f = 0; f < world.faces().size(); ++f) {
    const brep::Face& face = world.faces()[f];
    world_radius_[f] = scene::faceRadius(world, face);
    forCells(bounds(world, face, params_.eta.plane_distance_max_m),
             [&](std::int64_t key) { cells_.emplace_back(key, static_cast<std::uint32_t>(f)); });
  }
  std::sort(cells_.begin(), cells_.end());
}

template <typename F>
void ChangeDetector::forEachCandidate(const brep::BRep& current, const brep::Face& g, F&& visit) {
  ++stamp_value_;
  forCells(bounds(current, g, params_.eta.plane_distance_max_m), [&](std::int64_t key) {
    auto it = std::lower_bound(cells_.begin(), cells_.end(), std::make_pair(key, std::uint32_t{0}));
    for (; it != cells_.end() && it->first == key; ++it) {
      if (stamp_[it->second] == stamp_value_) continue;
      stamp_[it->second] = stamp_value_;
      visit(it->second);
    }
  });
}

namespace {

// Projections of the same size, each of its own B-Rep, and finite planes.
void checkInputs(const brep::BRep& world, const brep::BRep& current, const scene::Projection& pw,
                 const scene::Projection& pc) {
  if (pw.width != pc.width || pw.height != pc.height || pw.face_id.size() != pc.face_id.size()) {
    throw Error(fmt::format("classify: projections differ in size ({} x {} and {} x {})", pw.width, pw.height, pc.width,
                            pc.height));
  }
  if (pw.face_pixels.size() != world.faces().size() || pc.face_pixels.size() != current.faces().size()) {
    throw Error("classify: a projection does not belong to its B-Rep (face counts differ)");
  }
  checkPlanes(world, "world");
  checkPlanes(current, "current");
}

// What the view shows at a pixel of world face f: nothing, a surface at f's depth, behind f (seen
// through: beyond the margin), just behind it (neither) or in front of it. Only measurable interior
// pixels count as evidence.
inline void countWorldPixel(WorldEvidence& e, bool measurable, bool current_empty, float zw, float zc, float tol,
                            float through_tol) {
  ++e.pixels;
  if (!measurable) return;
  ++e.measurable;
  if (current_empty) {
    ++e.missing;
  } else if (std::abs(zc - zw) <= tol) {
    ++e.same;
  } else if (zc > zw + through_tol) {
    ++e.behind;
  } else if (zc > zw) {
    ++e.near_behind;
  } else {
    ++e.front;
  }
}

// What W shows at a pixel of current face g; true when it is a surface at g's depth.
inline bool countCurrentPixel(CurrentEvidence& e, bool world_empty, float zw, float zc, float tol) {
  ++e.pixels;
  if (world_empty) {
    ++e.missing;
    return false;
  }
  if (std::abs(zc - zw) <= tol) {
    ++e.same;
    return true;
  }
  if (zw > zc) {
    ++e.before;
  } else {
    ++e.beyond;
  }
  return false;
}

// One pixel where world face fw and current face fc are at the same depth. A world face is mostly
// paired with the same current face row after row: count into its last entry, so the list holds about
// one entry per pair, not one per run of pixels. A free function in this file, so that the compiler
// inlines it into the pixel loop (a member of an exported class is called through the PLT per pixel).
inline void countPairPixel(std::vector<std::pair<std::uint64_t, std::uint32_t>>& pairs,
                           std::vector<std::uint32_t>& pair_slot, std::uint32_t fw, std::uint32_t fc) {
  const std::uint64_t key = (std::uint64_t{fw} << 32) | fc;
  std::uint32_t& slot = pair_slot[fw];
  if (slot < pairs.size() && pairs[slot].first == key) {
    ++pairs[slot].second;
  } else {
    slot = static_cast<std::uint32_t>(pairs.size());
    pairs.emplace_back(key, 1u);
  }
}

bool isValidated(const WorldEvidence& e) { return !e.through && (!e.partners.empty() || e.present); }

bool isShare(std::uint32_t n, double fraction, std::uint32_t of) {
  return static_cast<double>(n) >= fraction * static_cast<double>(of);
}

}  // namespace

ChangeSet ChangeDetector::classify(const brep::BRep& world, const brep::BRep& current, const scene::Projection& pw,
                                   const scene::Projection& pc) {
  ChangeSet out;
  classify(world, current, pw, pc, out);
  return out;
}

void ChangeDetector::classify(const brep::BRep& world, const brep::BRep& current, const scene::Projection& pw,
                              const scene::Projection& pc, ChangeSet& out) {
  classify(world, current, pw, pc, {}, out);
}

void ChangeDetector::classify(const brep::BRep& world, const brep::BRep& current, const scene::Projection& pw,
                              const scene::Projection& pc, std::span<const float> measured_depth_m, ChangeSet& out) {
  clear(out);
  checkInputs(world, current, pw, pc);
  if (!measured_depth_m.empty() && measured_depth_m.size() != pw.face_id.size()) {
    throw Error(fmt::format("classify: the measured depth has {} pixels, the projections {} x {}",
                            measured_depth_m.size(), pw.width, pw.height));
  }
  out.params = params_;
  out.world.resize(world.faces().size());
  out.current.resize(current.faces().size());
  for (std::size_t f = 0; f < world.faces().size(); ++f) out.world[f].id = world.faces()[f].id;
  for (std::size_t g = 0; g < current.faces().size(); ++g) out.current[g].id = current.faces()[g].id;
  try {
    countPixels(world, current, pw, pc, measured_depth_m, out);
    if (partners_of_current_.size() < current.faces().size()) partners_of_current_.resize(current.faces().size());
    for (auto& list : partners_of_current_) list.clear();
    pairByGeometry(world, current, out);
    pairByPixels(world, current, out);
    decideWorldSets(out);
    decideSuperseded(world, out);
  } catch (...) {
    clear(out);
    throw;
  }
}

void ChangeDetector::clear(ChangeSet& out) {
  for (auto* set : {&out.added, &out.validated, &out.removed, &out.occluded, &out.superseded, &out.explained})
    set->clear();
  // The partner lists go to the spares, so the next view's lists reuse their capacity.
  for (auto& [id, list] : out.partners) spare_lists_.push_back(std::move(list));
  out.partners.clear();
  for (WorldEvidence& e : out.world) {
    std::vector<brep::FaceId> partners = std::move(e.partners);
    partners.clear();
    e = WorldEvidence{};
    e.partners = std::move(partners);
  }
  for (CurrentEvidence& e : out.current) e = CurrentEvidence{};
}

namespace {

// What the pixel pass reads, fixed for a view.
struct PixelPass {
  const FaceIndex& world_face;
  const FaceIndex& current_face;
  const scene::Projection& pw;
  const scene::Projection& pc;
  const float* measured;  // the view's measured depth per pixel, or null: then φ(C)'s depth is what C shows
  float d0, k2;
  float through_k;             // through_margin
  float pose_t, pose_r;        // δ's widening by the pose uncertainty: pose_t + pose_r · z (metres) ...
  float pose_px_r, pose_px_t;  // ... and the image shift it allows: pose_px_r + pose_px_t / z (pixels)

  // Rows [j0, j1): the evidence of every face into world / current, the same-depth pixels of face
  // pairs into pairs (pair_slot: each world face's last entry).
  void countRows(std::size_t j0, std::size_t j1, std::vector<WorldEvidence>& world,
                 std::vector<CurrentEvidence>& current, std::vector<std::pair<std::uint64_t, std::uint32_t>>& pairs,
                 std::vector<std::uint32_t>& pair_slot) const {
    const auto w = static_cast<std::size_t>(pw.width);
    const auto h = static_cast<std::size_t>(pw.height);
    const brep::FaceId* ids_w = pw.face_id.data();
    const brep::FaceId* ids_c = pc.face_id.data();
    for (std::size_t j = j0; j < j1; ++j) {
      // Consecutive pixels mostly show the same face: look the index up once per run.
      brep::FaceId run_w = brep::kNoFace, run_c = brep::kNoFace;
      std::uint32_t fw = UINT32_MAX, fc = UINT32_MAX;
      for (std::size_t i = 0; i < w; ++i) {
        const std::size_t k = j * w + i;
        const brep::FaceId idw = ids_w[k], idc = ids_c[k];
        if (idw == brep::kNoFace && idc == brep::kNoFace) continue;
        if (idw != run_w) {
          run_w = idw;
          fw = idw == brep::kNoFace ? UINT32_MAX : world_face(idw);
        }
        if (idc != run_c) {
          run_c = idc;
          fc = idc == brep::kNoFace ? UINT32_MAX : current_face(idc);
        }
        const float zw = pw.depth_m[k];
        const float zc = pc.depth_m[k];
        const float z = std::min(zw, zc);
        const float tol = d0 + k2 * z * z + pose_t + pose_r * z;
        if (idw != brep::kNoFace) {
          // Evidence only from f's interior (all four neighbours show f): a pose or reconstruction
          // error of a pixel at a face's border must not read as seeing through it.
          const bool interior = i > 0 && i + 1 < w && j > 0 && j + 1 < h && ids_w[k - 1] == idw &&
                                ids_w[k + 1] == idw && ids_w[k - w] == idw && ids_w[k + w] == idw;
          // The measured depth is evidence of presence only: at f's depth the view shows f whatever C
          // shows there; anything else is read from C, a reconstructed surface (a stray or unreconstructed
          // measurement behind f is not taken as seeing through it).
          const float off_f = measured != nullptr ? measured[k] - zw : std::numeric_limits<float>::quiet_NaN();
          // With an uncertain pose f may lie a few pixels aside: its depth changes by its slope
          // (metres per pixel) times that shift (pose_px_r + pose_px_t / z pixels) there.
          float tol_w = tol;
          if (interior && (pose_px_r > 0 || pose_px_t > 0)) {
            const float slope = 0.5f * std::max(std::abs(pw.depth_m[k + 1] - pw.depth_m[k - 1]),
                                                std::abs(pw.depth_m[k + w] - pw.depth_m[k - w]));
            tol_w += slope * (pose_px_r + pose_px_t / zw);
          }
          const bool measured_at_f = std::abs(off_f) <= d0 + k2 * zw * zw + pose_t + pose_r * zw +
                                                            (tol_w - tol);  // false without a measurement
          const bool measurable = interior && (pw.flags[k] & scene::kMeasurable);
          countWorldPixel(world[fw], measurable, !measured_at_f && idc == brep::kNoFace, zw, measured_at_f ? zw : zc,
                          tol_w, through_k * tol_w);
          // How well f and C fit the measurement where both agree with it (S's evidence).
          if (measured_at_f && measurable && idc != brep::kNoFace && std::abs(measured[k] - zc) <= tol) {
            WorldEvidence& e = world[fw];
            ++e.fit_pixels;
            e.fit_world_m += std::abs(off_f);
            e.fit_world_signed_m += off_f;
            e.fit_current_m += std::abs(measured[k] - zc);
          }
        }
        if (idc != brep::kNoFace && countCurrentPixel(current[fc], idw == brep::kNoFace, zw, zc, tol)) {
          countPairPixel(pairs, pair_slot, fw, fc);
        }
      }
    }
  }
};

// The counts of the pixel pass's second half into the first's.
void addCounts(WorldEvidence& e, const WorldEvidence& c) {
  e.pixels += c.pixels;
  e.measurable += c.measurable;
  e.same += c.same;
  e.behind += c.behind;
  e.near_behind += c.near_behind;
  e.front += c.front;
  e.missing += c.missing;
  e.fit_pixels += c.fit_pixels;
  e.fit_world_m += c.fit_world_m;
  e.fit_world_signed_m += c.fit_world_signed_m;
  e.fit_current_m += c.fit_current_m;
}
void addCounts(CurrentEvidence& e, const CurrentEvidence& c) {
  e.pixels += c.pixels;
  e.same += c.same;
  e.before += c.before;
  e.beyond += c.beyond;
  e.missing += c.missing;
}

}  // namespace

void ChangeDetector::setPoseUncertainty(double sigma_translation_m, double sigma_rotation_rad, double focal_px) {
  if (!(sigma_translation_m >= 0) || !(sigma_rotation_rad >= 0) || !(focal_px >= 0) ||
      !std::isfinite(sigma_translation_m) || !std::isfinite(sigma_rotation_rad) || !std::isfinite(focal_px)) {
    throw Error(
        fmt::format("setPoseUncertainty: the pose's 1σ and the focal length must be finite and non-negative, not {} m, "
                    "{} rad and {} px",
                    sigma_translation_m, sigma_rotation_rad, focal_px));
  }
  pose_focal_px_ = focal_px;
  pose_sigma_t_m_ = sigma_translation_m;
  pose_sigma_rad_ = sigma_rotation_rad;
}

void ChangeDetector::countPixels(const brep::BRep& world, const brep::BRep& current, const scene::Projection& pw,
                                 const scene::Projection& pc, std::span<const float> measured, ChangeSet& out) {
  const FaceIndex world_face(world, world_table_, "world");
  const FaceIndex current_face(current, current_table_, "current");
  pairs_.clear();
  pair_slot_.assign(world.faces().size(), UINT32_MAX);
  const PixelPass pass{world_face,
                       current_face,
                       pw,
                       pc,
                       measured.empty() ? nullptr : measured.data(),
                       static_cast<float>(params_.phi.depth_tol_m),
                       static_cast<float>(params_.phi.depth_tol_per_m2),
                       static_cast<float>(params_.phi.through_margin),
                       static_cast<float>(params_.phi.pose_sigma_k * pose_sigma_t_m_),
                       static_cast<float>(params_.phi.pose_sigma_k * pose_sigma_rad_),
                       static_cast<float>(params_.phi.pose_sigma_k * pose_focal_px_ * pose_sigma_rad_),
                       static_cast<float>(params_.phi.pose_sigma_k * pose_focal_px_ * pose_sigma_t_m_)};
  const auto h = static_cast<std::size_t>(pw.height);
  core::Worker* worker = h >= 64 ? worker_.get() : nullptr;
  if (worker == nullptr) {
    pass.countRows(0, h, out.world, out.current, pairs_, pair_slot_);
    return;
  }
  // The lower half of the rows on the second thread, into its own counts (sized here: the worker's
  // part neither allocates beyond its pair list nor throws but for a face ID the models lack).
  world_half_.assign(out.world.size(), WorldEvidence{});
  current_half_.assign(out.current.size(), CurrentEvidence{});
  pairs_half_.clear();
  pair_slot_half_.assign(world.faces().size(), UINT32_MAX);
  const std::size_t mid = h / 2;
  core::splitInTwo(worker, [&](int half) {
    if (half == 0) {
      pass.countRows(0, mid, out.world, out.current, pairs_, pair_slot_);
      return;
    }
    try {
      pass.countRows(mid, h, world_half_, current_half_, pairs_half_, pair_slot_half_);
    } catch (const Error&) {
      throw;
    } catch (...) {
      throw Error("classify: the pixel pass's second thread failed");
    }
  });
  for (std::size_t f = 0; f < out.world.size(); ++f) addCounts(out.world[f], world_half_[f]);
  for (std::size_t g = 0; g < out.current.size(); ++g) addCounts(out.current[g], current_half_[g]);
  pairs_.insert(pairs_.end(), pairs_half_.begin(), pairs_half_.end());  // summed per pair in pairByPixels
}

void ChangeDetector::addPartner(std::uint32_t f, std::uint32_t g, const brep::BRep& current, ChangeSet& out) {
  auto& list = partners_of_current_[g];
  if (std::find(list.begin(), list.end(), f) != list.end()) return;
  list.push_back(f);
  out.world[f].partners.push_back(current.faces()[g].id);
}

void ChangeDetector::pairByGeometry(const brep::BRep& world, const brep::BRep& current, ChangeSet& out) {
  // Candidates come from a grid over the world faces' bounding boxes; cheap rejections (normal,
  // plane distance, bounding spheres) run before the overlap (brep::intersectionArea).
  buildCellIndex(world);
  for (std::size_t g = 0; g < current.faces().size(); ++g) {
    const brep::Face& gf = current.faces()[g];
    const double rg = scene::faceRadius(current, gf);
    forEachCandidate(current, gf, [&](std::uint32_t f) {
      if (scene::planesAgree(world.faces()[f], gf, params_.eta, cos_normal_, world_radius_[f], rg) &&
          scene::overlapEnough(world, static_cast<brep::Index>(f), current, gf, params_.eta)) {
        addPartner(f, static_cast<std::uint32_t>(g), current, out);
      }
    });
  }
}

void ChangeDetector::pairByPixels(const brep::BRep& world, const brep::BRep& current, ChangeSet& out) {
  // Faces that share enough pixels at the same depth and agree in normal are partners too, however
  // differently the two reconstructions cut the surface. First the counts of each pair are summed.
  std::sort(pairs_.begin(), pairs_.end());
  std::size_t unique = 0;
  for (std::size_t k = 0; k < pairs_.size(); ++k) {
    if (unique > 0 && pairs_[unique - 1].first == pairs_[k].first) {
      pairs_[unique - 1].second += pairs_[k].second;
    } else {
      pairs_[unique++] = pairs_[k];
    }
  }
  pairs_.resize(unique);
  const std::uint32_t seen_min = seenPixelsMin();
  for (const auto& [key, count] : pairs_) {
    const auto f = static_cast<std::uint32_t>(key >> 32);
    const auto g = static_cast<std::uint32_t>(key & 0xFFFFFFFFu);
    if (count >= seen_min && world.faces()[f].plane.normal.dot(current.faces()[g].plane.normal) >= cos_normal_) {
      addPartner(f, g, current, out);
    }
  }
}

void ChangeDetector::decideWorldSets(ChangeSet& out) {
  // A world face's set follows from its evidence: R iff `through`, V iff not R and partnered or present.
  const std::uint32_t seen_min = seenPixelsMin();
  const VisibilityParams& phi = params_.phi;
  for (WorldEvidence& e : out.world) {
    const std::uint32_t seen = e.same + e.behind;
    e.visible = e.measurable > 0 && seen >= seen_min && isShare(seen, phi.seen_fraction_min, e.measurable);
    e.through = e.behind >= seen_min && isShare(e.behind, phi.seen_through_min, e.measurable);
    e.present = e.same >= seen_min && isShare(e.same, phi.present_fraction_min, e.measurable);
    e.nothing_measured = e.measurable >= kNothingMeasuredPixelsMin && e.missing >= kNothingMeasuredShare * e.measurable;
    if (e.through) {
      out.removed.push_back(e.id);
    } else if (isValidated(e)) {
      out.validated.push_back(e.id);
      if (!e.partners.empty()) {
        std::vector<brep::FaceId> list;
        if (!spare_lists_.empty()) {
          list = std::move(spare_lists_.back());
          spare_lists_.pop_back();
        }
        list.assign(e.partners.begin(), e.partners.end());
        out.partners.emplace_back(e.id, std::move(list));
      }
    } else {
      out.occluded.push_back(e.id);
    }
  }
}

void ChangeDetector::decideCurrentSets(ChangeSet& out) const {
  // A current face partnered with a validated face is not new; one mostly at the depth of a kept
  // world face (V \ S or O) is explained; the rest is A.
  out.added.clear();
  out.explained.clear();
  for (CurrentEvidence& e : out.current) e.same_kept = 0;
  for (const auto& [key, count] : pairs_) {
    const WorldEvidence& f = out.world[static_cast<std::size_t>(key >> 32)];
    if (!f.through && !f.superseded) out.current[static_cast<std::size_t>(key & 0xFFFFFFFFu)].same_kept += count;
  }
  const std::uint32_t seen_min = seenPixelsMin();
  for (std::size_t g = 0; g < out.current.size(); ++g) {
    const auto& list = partners_of_current_[g];
    const CurrentEvidence& e = out.current[g];
    if (std::any_of(list.begin(), list.end(), [&](std::uint32_t f) { return isValidated(out.world[f]); })) continue;
    if (e.same_kept >= seen_min && isShare(e.same_kept, params_.phi.explained_fraction_min, e.pixels)) {
      out.explained.push_back(e.id);
    } else {
      out.added.push_back(e.id);
    }
  }
}

// S: a face crosses the measured surface when the measurement's mean signed distance from it is at
// most this share of the mean distance (a plane through two facets has about 0; a displaced face 1).
constexpr double kCrossingShareMax = 0.5;

void ChangeDetector::decideSuperseded(const brep::BRep& world, ChangeSet& out) {
  // Candidates: validated without a partner (by depth alone), a worse fit to the measurement than
  // C's surface on the same pixels, and crossing the measured surface (measured on both sides of it;
  // a face displaced to one side, as a pose error moves a whole world, is not a poor plane). They
  // explain no current face, so C's faces there can be A.
  const std::uint32_t seen_min = seenPixelsMin();
  const VisibilityParams& phi = params_.phi;
  const double pose_margin_m = phi.pose_sigma_k * (pose_sigma_t_m_ + pose_sigma_rad_ * 1.0);  // at 1 m
  bool any = false;
  for (std::size_t f = 0; f < out.world.size(); ++f) {
    WorldEvidence& e = out.world[f];
    e.superseded = isValidated(e) && e.partners.empty() && !world.faces()[f].working_surface &&
                   e.fit_pixels >= seen_min &&
                   e.fit_world_m > phi.supersede_fit_ratio * e.fit_current_m +
                                       (phi.supersede_fit_margin_m + pose_margin_m) * e.fit_pixels &&
                   std::abs(e.fit_world_signed_m) <= kCrossingShareMax * e.fit_world_m;
    any = any || e.superseded;
  }
  decideCurrentSets(out);
  if (!any) return;
  // Kept only where A's faces cover the candidate at its depth: the surface stays in the model.
  added_mark_.assign(out.current.size(), false);
  for (std::size_t g = 0, a = 0; g < out.current.size() && a < out.added.size(); ++g) {
    if (out.current[g].id != out.added[a]) continue;  // A is in C's order
    added_mark_[g] = true;
    ++a;
  }
  cover_.assign(out.world.size(), 0);
  for (const auto& [key, count] : pairs_) {
    if (added_mark_[static_cast<std::size_t>(key & 0xFFFFFFFFu)]) cover_[static_cast<std::size_t>(key >> 32)] += count;
  }
  bool dropped = false;
  for (std::size_t f = 0; f < out.world.size(); ++f) {
    WorldEvidence& e = out.world[f];
    if (!e.superseded) continue;
    if (isShare(cover_[f], phi.supersede_cover_min, e.measurable) && cover_[f] >= seen_min) {
      out.superseded.push_back(e.id);
    } else {
      e.superseded = false;
      dropped = true;
    }
  }
  // A candidate that stays explains C's faces again (S only shrinks here: what A loses is covered by
  // a kept world face).
  if (dropped) decideCurrentSets(out);
}

std::uint32_t ChangeDetector::seenPixelsMin() const {
  return static_cast<std::uint32_t>(std::max(0, params_.phi.seen_pixels_min));
}

nlohmann::json ChangeSet::toJson() const {
  nlohmann::json j;
  j["added"] = added;
  j["validated"] = validated;
  j["removed"] = removed;
  j["occluded"] = occluded;
  j["superseded"] = superseded;
  j["explained"] = explained;
  nlohmann::json jp = nlohmann::json::object();
  for (const auto& [f, gs] : partners) jp[std::to_string(f)] = gs;
  j["partners"] = jp;
  nlohmann::json ew = nlohmann::json::object();
  for (const auto& e : world) {
    ew[std::to_string(e.id)] = {{"pixels", e.pixels},   {"measurable", e.measurable},   {"same", e.same},
                                {"behind", e.behind},   {"near_behind", e.near_behind}, {"front", e.front},
                                {"missing", e.missing}, {"visible", e.visible},         {"through", e.through},
                                {"present", e.present}, {"partners", e.partners}};
    if (e.fit_pixels > 0) {
      // The fit of S, as mean distances of the measurement from f and from C (millimetres).
      ew[std::to_string(e.id)]["fit"] = {{"pixels", e.fit_pixels},
                                         {"world_mm", 1000.0 * e.fit_world_m / e.fit_pixels},
                                         {"current_mm", 1000.0 * e.fit_current_m / e.fit_pixels},
                                         {"world_signed_mm", 1000.0 * e.fit_world_signed_m / e.fit_pixels},
                                         {"superseded", e.superseded}};
    }
  }
  nlohmann::json ec = nlohmann::json::object();
  for (const auto& e : current) {
    ec[std::to_string(e.id)] = {{"pixels", e.pixels}, {"same", e.same},       {"before", e.before},
                                {"beyond", e.beyond}, {"missing", e.missing}, {"same_kept", e.same_kept}};
  }
  j["evidence"] = {{"world", ew}, {"current", ec}};
  j["params"] = paramsToJson(params);
  return j;
}

}  // namespace facet::change
