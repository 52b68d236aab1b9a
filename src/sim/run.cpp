// Scenarios through the real pipeline (simulated N10 → reconstruct → SceneTracker), expectations
// checked against the ground truth, pictures, and the paper's dynamic-vs-static comparison.
#include "facet/sim/run.hpp"

#include <facet/sim/recog_scene.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <numbers>
#include <numeric>
#include <nlohmann/json.hpp>
#include <set>
#include <tuple>

#include "core/paths.hpp"
#include "core/image_io.hpp"
#include "core/json_util.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/tracker/tracker.hpp"
#include "sim/run_internal.hpp"

namespace facet::sim {

std::uint64_t detail::mix(std::uint64_t a, std::uint64_t b) {
  std::uint64_t x = a * 0x9E3779B97F4A7C15ull ^ (b + 0x632BE59BD9B4E019ull + (a << 6) + (a >> 2));
  x ^= x >> 31;
  return x * 0xBF58476D1CE4E5B9ull;
}

const detail::ModelFrame* detail::ModelFrames::find(const std::string& model) {
  if (const auto it = frames_.find(model); it != frames_.end()) return &it->second;
  const brep::ObjectModel* m = database_.find(model);
  if (!m) return nullptr;
  ModelFrame f;
  f.symmetries = recog::symmetryGroup(m->brep);
  for (const auto& v : m->brep.vertices()) f.reference += v.position;
  if (!m->brep.vertices().empty()) f.reference /= static_cast<double>(m->brep.vertices().size());
  return &frames_.emplace(model, std::move(f)).first->second;
}

RobotSetup detail::robotFor(const RunParams& params, const Scenario& scenario) {
  RobotSetup robot = params.robot;
  if (scenario.T_world_base) robot.T_world_base = *scenario.T_world_base;
  return robot;
}

namespace {

using detail::mix;
using detail::ModelFrame;
using detail::ModelFrames;

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

bool maybe(const brep::Face& f, const brep::Face& g, const change::CorrespondenceParams& eta) {
  if (f.plane.normal.dot(g.plane.normal) < std::cos(eta.normal_angle_max_rad)) return false;
  return std::abs(f.plane.signedDistance(g.centroid)) <= eta.plane_distance_max_m ||
         std::abs(g.plane.signedDistance(f.centroid)) <= eta.plane_distance_max_m;
}

bool matchesAny(const brep::Face& f, const brep::BRep& fb, const brep::BRep& other, const change::CorrespondenceParams& eta) {
  for (const auto& g : other.faces()) {
    if (maybe(f, g, eta) && change::correspond(f, fb, g, other, eta)) return true;
  }
  return false;
}

void writeFacesPng(const gpu::Projection& p, const std::filesystem::path& path) {
  std::vector<std::uint8_t> rgb(3 * p.face_id.size(), 35);
  float zmin = std::numeric_limits<float>::infinity(), zmax = 0;
  for (float z : p.depth_m) {
    if (std::isfinite(z)) zmin = std::min(zmin, z), zmax = std::max(zmax, z);
  }
  for (std::size_t k = 0; k < p.face_id.size(); ++k) {
    if (p.face_id[k] == brep::kNoFace) continue;
    const auto c = brep::faceColor(p.face_id[k]);
    const float t = zmax > zmin ? (p.depth_m[k] - zmin) / (zmax - zmin) : 0.0f;
    const float shade = 1.0f - 0.45f * t;  // near is bright
    for (int ch = 0; ch < 3; ++ch) rgb[3 * k + static_cast<std::size_t>(ch)] = static_cast<std::uint8_t>(shade * static_cast<float>(c[static_cast<std::size_t>(ch)]));
  }
  io::writePngRgb(path, p.width, p.height, rgb);
}

void writeCloudPng(const recon::OrganizedCloud& cloud, const std::filesystem::path& path) {
  std::vector<std::uint8_t> rgb(3 * cloud.points.size(), 0);
  float zmin = std::numeric_limits<float>::infinity(), zmax = 0;
  for (const auto& q : cloud.points) {
    if (recon::OrganizedCloud::valid(q)) zmin = std::min(zmin, q.z()), zmax = std::max(zmax, q.z());
  }
  for (std::size_t k = 0; k < cloud.points.size(); ++k) {
    const auto& q = cloud.points[k];
    if (!recon::OrganizedCloud::valid(q)) {
      rgb[3 * k] = 60;  // missing: dark red
      continue;
    }
    const float t = zmax > zmin ? (q.z() - zmin) / (zmax - zmin) : 0.0f;
    const auto g = static_cast<std::uint8_t>(std::clamp(255.0f * (1.0f - 0.8f * t), 0.0f, 255.0f));
    rgb[3 * k] = rgb[3 * k + 1] = rgb[3 * k + 2] = g;
  }
  io::writePngRgb(path, cloud.width, cloud.height, rgb);
}

// Ground-truth tolerances: the simulation's own, fixed, and stricter than the classifier's, so the
// truth the tests judge by does not move with the ChangeParams under test (issue 19).
//
// A current face is an owner's when at least this share of its labelled pixels shows that owner's
// scene faces: a patch the reconstruction grew across two things is evidence for neither.
constexpr double kOwnerPixelShareMin = 0.7;
// An expectation about a set holds for at least this share of the owner's faces the view decides on:
// one face of five in R is not an object found removed.
constexpr double kExpectedShareMin = 0.5;
// A world face is one the view decides on when at least this many of its pixels in φ(W) are
// measurable; below it (a sliver, a grazing wall) O is a fair answer. The classifier asks for
// 30 pixels of evidence by default; this is more than three times that.
constexpr std::size_t kInViewPixelsMin = 100;
// A new world face is the added current face it was inserted from when their normals agree within
// 2.6° and their centroids within 5 mm (updateWorld inserts C's loops as they are, up to snapping);
// otherwise a piece split off a merged face when in that face's plane within 2 mm.
constexpr double kSameNormalCosMin = 0.999;
constexpr double kInsertedCentroidMax_m = 0.005;
constexpr double kSplitPlaneDistanceMax_m = 0.002;
// Recognition scoring: a hypothesis within 5 mm and 3° of a placement of its model is right; a
// placement is recognisable once the world η-matches 30 % of its non-bottom area (the simulated
// recogniser asks for 25 %, the facet one for a coverage of 25 %: a little slack for either).
constexpr double kRightTranslationMax_m = 0.005;
constexpr double kRightRotationMax_rad = 3.0 * std::numbers::pi / 180.0;
constexpr double kRecognisableAreaMin = 0.3;

bool samePlacement(const FaceOwner& a, const FaceOwner& b) {
  return a.kind == b.kind && a.object == b.object && a.version == b.version;
}

// "table", "arm", or the object id: what an expectation names (every version of an object).
std::string ownerKey(const FaceOwner& o) {
  switch (o.kind) {
    case FaceOwner::Kind::kTable: return "table";
    case FaceOwner::Kind::kArm: return "arm";
    case FaceOwner::Kind::kObject: break;
  }
  return o.object;
}

// For the reports' sets: "a" (there now), "a#0 (gone)", "arm", "table".
std::string reportName(const FaceOwner& o, bool present) {
  if (o.kind != FaceOwner::Kind::kObject || present) return ownerKey(o);
  return fmt::format("{}#{} (gone)", o.object, o.version);
}

// For false removals and notes: "o3 (mug#0)", with the model from the placements so far.
std::string placementName(const FaceOwner& o, const std::vector<PlacedObject>& history) {
  if (o.kind != FaceOwner::Kind::kObject) return ownerKey(o);
  std::string model = "?";
  for (const auto& h : history) {
    if (h.object == o.object && h.version == o.version) model = h.model;
  }
  return fmt::format("{} ({}#{})", o.object, model, o.version);
}

// The table is always there; an arm only in its own view; an object at the placement it had.
bool presentIn(const FaceOwner& o, const SceneState& state, std::uint32_t view) {
  switch (o.kind) {
    case FaceOwner::Kind::kTable: return true;
    case FaceOwner::Kind::kArm: return state.arm.has_value() && o.version == view;
    case FaceOwner::Kind::kObject: break;
  }
  return std::any_of(state.objects.begin(), state.objects.end(),
                     [&](const SceneObject& x) { return x.id == o.object && x.version == o.version; });
}

// At the end of a run, against the static run's scene: the present objects and the table, no arm.
bool inFinalScene(const FaceOwner& o, const std::vector<PlacedObject>& present) {
  if (o.kind != FaceOwner::Kind::kObject) return o.kind == FaceOwner::Kind::kTable;
  return std::any_of(present.begin(), present.end(), [&](const PlacedObject& p) { return p.object == o.object && p.version == o.version; });
}

// World face → the vote of the surface it came from, kept across views (entries leave with their faces).
using Origins = std::map<brep::FaceId, PixelVote>;

// The faces of `origins` that are one owner's (share ≥ kOwnerPixelShareMin).
std::map<brep::FaceId, FaceOwner> attributedOnly(const Origins& origins) {
  std::map<brep::FaceId, FaceOwner> out;
  for (const auto& [id, v] : origins) {
    if (v.attributed()) out.emplace(id, v.owner);
  }
  return out;
}

// The added current face `f` (new in the world) was inserted from, if any.
const PixelVote* insertedFrom(const brep::Face& f, const brep::BRep& current, const change::ChangeSet& changes,
                              const std::map<brep::FaceId, PixelVote>& votes) {
  const PixelVote* best = nullptr;
  double best_m = kInsertedCentroidMax_m;
  for (brep::FaceId g : changes.added) {
    const brep::Face& c = current.face(g);
    const auto it = votes.find(g);
    if (it == votes.end() || f.plane.normal.dot(c.plane.normal) < kSameNormalCosMin) continue;
    const double d_m = (f.centroid - c.centroid).norm();
    if (d_m < best_m) best = &it->second, best_m = d_m;
  }
  return best;
}

// The merged world face `f` (new in the world) was split off, if any.
const PixelVote* splitFrom(const brep::Face& f, const brep::BRep& world_before, const update::UpdateReport& update,
                           const Origins& origins) {
  const PixelVote* best = nullptr;
  for (brep::FaceId m : update.merged) {
    const auto it = origins.find(m);
    if (it == origins.end() || world_before.findFace(m) == brep::kInvalid) continue;
    const brep::Face& w = world_before.face(m);
    if (f.plane.normal.dot(w.plane.normal) >= kSameNormalCosMin && std::abs(w.plane.signedDistance(f.centroid)) < kSplitPlaneDistanceMax_m)
      best = &it->second;
  }
  return best;
}

// World faces this update merged (into another, or absorbing partners) with a current face of another
// owner: the merged face keeps its own owner, so the bookkeeping says where it could not follow.
std::size_t crossOwnerMerges(const ViewReport& report, const Origins& origins, const std::map<brep::FaceId, PixelVote>& votes) {
  std::set<brep::FaceId> merged(report.update.merged.begin(), report.update.merged.end());
  for (const auto& d : report.update.deleted) {
    if (d.rule == update::DeletionRule::kMerged) merged.insert(d.face);
  }
  std::size_t n = 0;
  for (const auto& [f, partners] : report.changes.partners) {
    const auto it = origins.find(f);
    if (!merged.contains(f) || it == origins.end() || !it->second.attributed()) continue;
    const bool other = std::any_of(partners.begin(), partners.end(), [&](brep::FaceId g) {
      const auto v = votes.find(g);
      return v != votes.end() && v->second.attributed() && !samePlacement(v->second.owner, it->second.owner);
    });
    n += other ? 1 : 0;
  }
  return n;
}

// Carries the origins over one update: deleted faces leave, merged ones keep theirs, new faces take
// the vote of the added current face they were inserted from (or of the merged face they split off).
void carryOrigins(Origins& origins, const brep::BRep& world_before, const brep::BRep& world_after, const brep::BRep& current,
                  const ViewReport& report, const std::map<brep::FaceId, PixelVote>& votes) {
  for (const auto& d : report.update.deleted) origins.erase(d.face);
  for (const auto& f : world_after.faces()) {
    if (world_before.findFace(f.id) != brep::kInvalid) continue;
    const PixelVote* from = insertedFrom(f, current, report.changes, votes);
    if (!from) from = splitFrom(f, world_before, report.update, origins);
    if (from) origins[f.id] = *from;
  }
  std::erase_if(origins, [&](const auto& entry) { return world_after.findFace(entry.first) == brep::kInvalid; });
}

// The view's deletions (merges aside) of faces whose owner is still there: false removals. A
// superseded face is not one when a face the view added is its owner's (the surface lives on there);
// otherwise it is. A face without an origin record cannot be judged; it is listed, not guessed (by η)
// or skipped.
void judgeDeletions(const update::UpdateReport& update, const brep::BRep& world_before, const Origins& origins,
                    const std::vector<brep::FaceId>& added, const std::map<brep::FaceId, PixelVote>& votes,
                    const SceneState& state, std::uint32_t view, const std::vector<PlacedObject>& history, ViewResult& vr) {
  const auto added_by = [&](const FaceOwner& owner) {
    return std::any_of(added.begin(), added.end(), [&](brep::FaceId g) {
      const auto it = votes.find(g);
      return it != votes.end() && it->second.attributed() && it->second.owner.kind == owner.kind &&
             it->second.owner.object == owner.object && it->second.owner.version == owner.version;
    });
  };
  for (const auto& d : update.deleted) {
    if (d.rule == update::DeletionRule::kMerged) continue;  // its surface lives on in the face it was merged into
    if (world_before.findFace(d.face) == brep::kInvalid) continue;
    const auto it = origins.find(d.face);
    if (it == origins.end()) {
      vr.unrecorded_deletions.push_back(d.face);
      continue;
    }
    const PixelVote& o = it->second;
    if (d.rule == update::DeletionRule::kSuperseded && added_by(o.owner)) continue;
    if (presentIn(o.owner, state, view))
      vr.false_removals.push_back({d.face, placementName(o.owner, history), update::toString(d.rule), world_before.face(d.face).area_m2, o.share});
  }
}

// Counts per owner (ownerKey) of the view's sets, by the bookkeeping.
std::map<std::string, OwnerTally> tallyOwners(const brep::BRep& world_before, const brep::BRep& world_after,
                                              const gpu::Projection& world_projection, const change::ChangeSet& changes,
                                              const std::map<brep::FaceId, FaceOwner>& before,
                                              const std::map<brep::FaceId, FaceOwner>& after,
                                              const std::map<brep::FaceId, PixelVote>& votes) {
  std::map<brep::FaceId, std::size_t> measurable;
  for (std::size_t k = 0; k < world_projection.face_id.size(); ++k) {
    if (world_projection.face_id[k] != brep::kNoFace && world_projection.measurable(k)) ++measurable[world_projection.face_id[k]];
  }
  const std::set<brep::FaceId> R(changes.removed.begin(), changes.removed.end());
  const std::set<brep::FaceId> V(changes.validated.begin(), changes.validated.end());
  const std::set<brep::FaceId> A(changes.added.begin(), changes.added.end());
  const std::set<brep::FaceId> explained(changes.explained.begin(), changes.explained.end());
  std::map<std::string, OwnerTally> tally;
  for (const auto& f : world_before.faces()) {
    const auto it = before.find(f.id);
    if (it == before.end()) continue;
    OwnerTally& t = tally[ownerKey(it->second)];
    t.removed += R.contains(f.id) ? 1 : 0;
    if (measurable[f.id] < kInViewPixelsMin) continue;
    ++t.in_view;
    t.in_view_removed += R.contains(f.id) ? 1 : 0;
    t.in_view_validated += V.contains(f.id) ? 1 : 0;
    t.in_view_occluded += !R.contains(f.id) && !V.contains(f.id) ? 1 : 0;  // O = F_W \ (R ∪ V)
  }
  for (const auto& [g, vote] : votes) {
    if (!vote.attributed()) continue;
    OwnerTally& t = tally[ownerKey(vote.owner)];
    ++t.current;
    t.added += A.contains(g) ? 1 : 0;
    t.explained += explained.contains(g) ? 1 : 0;
  }
  for (const auto& f : world_after.faces()) {
    if (const auto it = after.find(f.id); it != after.end()) ++tally[ownerKey(it->second)].after;
  }
  return tally;
}

bool enough(std::size_t n, std::size_t of) {
  return of > 0 && static_cast<double>(n) >= kExpectedShareMin * static_cast<double>(of);
}

// "'a': expected in R, but R holds 1 of its 4 faces in view (V 0, O 3; 50 % needed)"; empty when
// the share is met.
std::string worldShareFailure(const std::string& who, char set, std::size_t in_set, const OwnerTally& t) {
  if (enough(in_set, t.in_view)) return {};
  if (t.in_view == 0)
    return fmt::format("'{}': expected in {}, but no face of it is in view (>= {} measurable pixels in phi(W))", who, set, kInViewPixelsMin);
  std::string others;
  for (const auto& [name, n] : {std::pair{'R', t.in_view_removed}, std::pair{'V', t.in_view_validated}, std::pair{'O', t.in_view_occluded}}) {
    if (name != set) others += fmt::format("{}{} {}", others.empty() ? "" : ", ", name, n);
  }
  return fmt::format("'{}': expected in {}, but {} holds {} of its {} faces in view ({}; {:.0f} % needed)", who, set, set, in_set,
                     t.in_view, others, 100 * kExpectedShareMin);
}

// The same for A, over the owner's current faces.
std::string addedShareFailure(const std::string& who, const OwnerTally& t) {
  if (enough(t.added, t.current)) return {};
  if (t.current == 0)
    return fmt::format("'{}': expected in A, but no current face is its (>= {:.0f} % of a face's pixels)", who, 100 * kOwnerPixelShareMin);
  return fmt::format("'{}': expected in A, but A holds {} of its {} current faces (explained by W {}, partners of V {}; {:.0f} % needed)",
                     who, t.added, t.current, t.explained, t.current - t.added - t.explained, 100 * kExpectedShareMin);
}

// Scores `hypotheses` against the placements present (RecognitionScore); one line per hypothesis.
RecognitionScore scoreRecognition(const std::vector<update::Hypothesis>& hypotheses, const std::vector<PlacedObject>& present,
                                  const brep::BRep& world, const change::CorrespondenceParams& eta, ModelFrames& frames,
                                  std::vector<std::string>& lines) {
  constexpr double kDeg = 180.0 / std::numbers::pi;
  RecognitionScore score;
  score.hypotheses = hypotheses.size();
  score.present = present.size();
  std::vector<bool> recognisable(present.size()), claimed(present.size());
  for (std::size_t i = 0; i < present.size(); ++i) {
    const ObjectMatch m = matchObject(present[i], world, eta);
    recognisable[i] = m.total_area_m2 > 0 && m.matched_area_m2 >= kRecognisableAreaMin * m.total_area_m2;
    score.recognisable += recognisable[i] ? 1 : 0;
  }
  for (const auto& h : hypotheses) {
    const ModelFrame* frame = frames.find(h.model);
    std::optional<std::size_t> best, nearest;
    recog::PoseError best_e, nearest_e;
    for (std::size_t i = 0; frame && i < present.size(); ++i) {
      if (present[i].model != h.model) continue;
      const recog::PoseError e = recog::poseError(h.T_world_model, present[i].T_world_object, frame->symmetries, frame->reference);
      if (!nearest || e.translation_m < nearest_e.translation_m) nearest = i, nearest_e = e;
      if (claimed[i] || e.translation_m > kRightTranslationMax_m || e.rotation_rad > kRightRotationMax_rad) continue;
      if (!best || e.translation_m < best_e.translation_m) best = i, best_e = e;
    }
    if (best) {
      claimed[*best] = true;
      ++score.right;
      score.translation_error_sum_m += best_e.translation_m;
      score.rotation_error_sum_rad += best_e.rotation_rad;
      lines.push_back(fmt::format("{} {}: right, {:.1f} mm {:.1f} deg ({}{})", h.id, h.model, 1e3 * best_e.translation_m,
                                  kDeg * best_e.rotation_rad, present[*best].object, recognisable[*best] ? "" : ", not yet recognisable"));
    } else if (nearest) {
      lines.push_back(fmt::format("{} {}: wrong, nearest {} at {:.1f} mm {:.1f} deg{}", h.id, h.model, present[*nearest].object,
                                  1e3 * nearest_e.translation_m, kDeg * nearest_e.rotation_rad, claimed[*nearest] ? " (found by another)" : ""));
    } else {
      lines.push_back(fmt::format("{} {}: wrong, no placement of that model is there", h.id, h.model));
    }
  }
  for (std::size_t i = 0; i < present.size(); ++i) {
    if (claimed[i]) ++(recognisable[i] ? score.found : score.found_early);
  }
  return score;
}

nlohmann::json recognitionJson(const RecognitionScore& r) {
  return {{"hypotheses", r.hypotheses},
          {"right", r.right},
          {"present", r.present},
          {"recognisable", r.recognisable},
          {"found", r.found},
          {"found_early", r.found_early},
          {"precision", r.precision()},
          {"recall", r.recall()},
          {"mean_translation_error_mm", 1e3 * r.meanTranslationError_m()},
          {"mean_rotation_error_deg", r.meanRotationError_rad() * 180.0 / std::numbers::pi}};
}

nlohmann::json poseErrorJson(const PoseErrorStats& s) {
  return {{"views", s.views},
          {"mean_translation_mm", s.meanTranslation_mm()},
          {"max_translation_mm", s.translation_max_mm},
          {"mean_rotation_deg", s.meanRotation_deg()},
          {"max_rotation_deg", s.rotation_max_deg}};
}

// The reported pose's figures at the top, the integrated pose's (after the tracker's registration)
// under "integrated".
nlohmann::json poseErrorJson(const PoseErrorSummary& e) {
  nlohmann::json j = poseErrorJson(e.reported);
  j["level"] = e.level;
  if (e.runs > 0) {
    j["hand_eye_translation_mm"] = e.meanHandEyeTranslation_mm();
    j["hand_eye_rotation_deg"] = e.meanHandEyeRotation_deg();
  }
  j["integrated"] = poseErrorJson(e.integrated);
  return j;
}

nlohmann::json plannedJson(const PlannedView& p) {
  const nbv::ScoreTerms& t = p.terms;
  nlohmann::json j = {{"candidate", p.candidate}, {"candidate_index", p.candidate_index}, {"random", p.random}};
  if (p.random) return j;
  j["score"] = {{"waiting", t.waiting},           {"unrecognised", t.unrecognised}, {"predicted", t.predicted},
                {"unseen_table", t.unseen_table}, {"stale", t.stale},               {"travel", t.travel},
                {"total", t.total}};
  const nbv::Plan& plan = p.plan;
  j["reason"] = plan.reason;
  j["stop_overruled"] = p.stopOverruled();
  j["waiting_faces"] = plan.waiting_faces;
  j["unrecognised_faces"] = plan.unrecognised_faces;
  j["predicted_faces"] = plan.predicted_faces;
  j["stale_faces"] = plan.stale_faces;
  j["unseen_table_share"] = plan.unseen_table_share;
  j["plan_ms"] = {{"render", plan.render_ms}, {"score", plan.score_ms}, {"total", p.planMs()}};
  return j;
}

}  // namespace

double RecognitionScore::precision() const {
  return hypotheses ? static_cast<double>(right) / static_cast<double>(hypotheses) : 1.0;
}
double RecognitionScore::recall() const {
  return recognisable ? static_cast<double>(found) / static_cast<double>(recognisable) : 1.0;
}
double RecognitionScore::meanTranslationError_m() const { return right ? translation_error_sum_m / static_cast<double>(right) : 0.0; }
double RecognitionScore::meanRotationError_rad() const { return right ? rotation_error_sum_rad / static_cast<double>(right) : 0.0; }

RecognitionScore& RecognitionScore::operator+=(const RecognitionScore& o) {
  hypotheses += o.hypotheses;
  right += o.right;
  present += o.present;
  recognisable += o.recognisable;
  found += o.found;
  found_early += o.found_early;
  translation_error_sum_m += o.translation_error_sum_m;
  rotation_error_sum_rad += o.rotation_error_sum_rad;
  return *this;
}

std::string describeRecognition(const RecognitionScore& r) {
  return fmt::format("precision {:.2f} ({}/{}), recall {:.2f} ({}/{}), pose error {:.1f} mm {:.1f} deg", r.precision(), r.right,
                     r.hypotheses, r.recall(), r.found, r.recognisable, 1e3 * r.meanTranslationError_m(),
                     r.meanRotationError_rad() * 180.0 / std::numbers::pi);
}

RecognitionScore ScenarioResult::recognition() const {
  RecognitionScore sum;
  for (const auto& v : views) sum += v.recognition;
  return sum;
}

bool PixelVote::attributed() const { return share >= kOwnerPixelShareMin; }

std::map<brep::FaceId, PixelVote> voteOwners(const std::vector<brep::FaceId>& labels, const std::vector<brep::FaceId>& truth_faces,
                                             const std::map<brep::FaceId, FaceOwner>& owner_of) {
  std::map<brep::FaceId, PixelVote> out;
  if (labels.size() != truth_faces.size()) return out;
  std::map<brep::FaceId, std::map<brep::FaceId, std::size_t>> votes;  // current face → scene face → pixels
  for (std::size_t k = 0; k < labels.size(); ++k) {
    if (labels[k] != brep::kNoFace && truth_faces[k] != brep::kNoFace) ++votes[labels[k]][truth_faces[k]];
  }
  for (const auto& [g, by_scene_face] : votes) {
    // Sum the scene faces' votes per owner (an object's facets all vote for the object).
    std::map<std::tuple<int, std::string, std::uint32_t>, std::size_t> by_owner;
    std::size_t pixels = 0;
    for (const auto& [sf, count] : by_scene_face) {
      const auto it = owner_of.find(sf);
      if (it == owner_of.end()) continue;
      by_owner[{static_cast<int>(it->second.kind), it->second.object, it->second.version}] += count;
      pixels += count;
    }
    if (by_owner.empty()) continue;
    const auto best = std::max_element(by_owner.begin(), by_owner.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
    PixelVote v;
    v.owner.kind = static_cast<FaceOwner::Kind>(std::get<0>(best->first));
    v.owner.object = std::get<1>(best->first);
    v.owner.version = std::get<2>(best->first);
    v.share = static_cast<double>(best->second) / static_cast<double>(pixels);
    v.pixels = pixels;
    out[g] = v;
  }
  return out;
}

std::vector<std::string> checkExpectation(const Expectation& e, const std::map<std::string, OwnerTally>& tally) {
  std::vector<std::string> failures;
  auto fail = [&](std::string s) {
    if (!s.empty()) failures.push_back(std::move(s));
  };
  auto of = [&](const std::string& who) {
    const auto it = tally.find(who);
    return it == tally.end() ? OwnerTally{} : it->second;
  };
  auto noneInR = [&](const std::string& who, const char* expected, const OwnerTally& t) {
    if (t.removed > 0) fail(fmt::format("'{}': expected {}, but {} of its faces are in R", who, expected, t.removed));
  };
  auto left = [&](const std::string& who, const char* expected, const OwnerTally& t) {
    if (t.after == 0) fail(fmt::format("'{}': {}, but no face of it is in the world after the update", who, expected));
  };
  for (const auto& o : e.removed) {
    const OwnerTally t = of(o);
    fail(worldShareFailure(o, 'R', t.in_view_removed, t));
    if (t.after > 0) fail(fmt::format("'{}': removed, but {} of its faces are left in the world", o, t.after));
  }
  for (const auto& o : e.occluded) {
    const OwnerTally t = of(o);
    fail(worldShareFailure(o, 'O', t.in_view_occluded, t));
    noneInR(o, "occluded", t);
    left(o, "occluded", t);
  }
  for (const auto& o : e.validated) {
    const OwnerTally t = of(o);
    fail(worldShareFailure(o, 'V', t.in_view_validated, t));
    noneInR(o, "validated", t);
    left(o, "validated", t);
  }
  for (const auto& o : e.added) {
    const OwnerTally t = of(o);
    fail(addedShareFailure(o, t));
    left(o, "added", t);
  }
  if (e.arm_added) {
    const OwnerTally t = of("arm");
    fail(addedShareFailure("arm", t));
    left("arm", "added", t);
  }
  if (e.arm_gone && of("arm").after > 0) fail(fmt::format("'arm': gone, but {} of its faces are left in the world", of("arm").after));
  return failures;
}

bool ScenarioResult::passed() const {
  for (const auto& v : views) {
    if (!v.failures.empty()) return false;
  }
  return true;
}

std::string ScenarioResult::toJson() const {
  nlohmann::json j;
  j["name"] = name;
  j["passed"] = passed();
  j["recognizer"] = std::string(recognizerName(recognizer));
  j["recognition"] = recognitionJson(recognition());
  j["final_world_faces"] = world.faces().size();
  j["pose_error"] = poseErrorJson(pose_error);
  if (!stopped.empty()) j["stopped"] = stopped;
  j["views"] = nlohmann::json::array();
  for (const auto& v : views) {
    nlohmann::json jv;
    jv["label"] = v.label;
    jv["view"] = v.view;
    std::vector<double> q;
    for (Eigen::Index k = 0; k < v.q_rad.size(); ++k) q.push_back(v.q_rad(k) * 180.0 / std::numbers::pi);
    jv["q_deg"] = q;
    jv["T_world_cam"] = json::fromPose(v.T_world_cam);
    jv["T_world_cam_true"] = json::fromPose(v.T_world_cam_true);
    jv["pose_error"] = {{"translation_mm", calib::translationErrorMm(v.T_world_cam_true, v.T_world_cam)},
                        {"rotation_deg", calib::rotationErrorDeg(v.T_world_cam_true, v.T_world_cam)}};
    jv["T_world_cam_integrated"] = json::fromPose(v.T_world_cam_integrated);
    jv["pose_error_integrated"] = {{"translation_mm", calib::translationErrorMm(v.T_world_cam_true, v.T_world_cam_integrated)},
                                   {"rotation_deg", calib::rotationErrorDeg(v.T_world_cam_true, v.T_world_cam_integrated)}};
    jv["cloud_points"] = v.cloud_points;
    jv["current_faces"] = v.current_faces;
    jv["world_faces_before"] = v.world_faces_before;
    jv["world_faces_after"] = v.world_faces_after;
    jv["added"] = v.added;
    jv["validated"] = v.validated;
    jv["removed"] = v.removed;
    jv["occluded"] = v.occluded;
    nlohmann::json owners_c = nlohmann::json::object(), owners_w = nlohmann::json::object();
    for (const auto& [id, o] : v.owners_current) owners_c[std::to_string(id)] = o;
    for (const auto& [id, o] : v.owners_world) owners_w[std::to_string(id)] = o;
    jv["owners_current"] = owners_c;
    jv["owners_world"] = owners_w;
    jv["deleted"] = v.deleted;
    jv["deletions"] = nlohmann::json::array();
    for (const auto& d : v.update.deleted) {
      nlohmann::json jd = {{"face", d.face}, {"rule", update::toString(d.rule)}};
      if (d.hypothesis) jd["hypothesis"] = *d.hypothesis;
      jv["deletions"].push_back(jd);
    }
    jv["inserted"] = v.update.inserted;
    jv["merged"] = v.update.merged;
    jv["not_inserted"] = nlohmann::json::array();
    for (const auto& [face, why] : v.update.not_inserted) jv["not_inserted"].push_back({{"face", face}, {"why", why}});
    jv["false_removals"] = nlohmann::json::array();
    for (const auto& fr : v.false_removals)
      jv["false_removals"].push_back({{"face", fr.face}, {"owner", fr.owner}, {"rule", fr.rule}, {"area_m2", fr.area_m2}, {"share", fr.share}});
    jv["unrecorded_deletions"] = v.unrecorded_deletions;
    jv["cross_owner_merges"] = v.cross_owner_merges;
    jv["tally"] = nlohmann::json::object();
    for (const auto& [who, t] : v.tally)
      jv["tally"][who] = {{"in_view", t.in_view},     {"in_view_removed", t.in_view_removed}, {"in_view_validated", t.in_view_validated},
                          {"in_view_occluded", t.in_view_occluded}, {"removed", t.removed}, {"current", t.current},
                          {"added", t.added},         {"explained", t.explained},             {"after", t.after}};
    jv["hypotheses"] = v.hypotheses;
    jv["recognitions"] = v.recognitions;
    jv["recognition"] = recognitionJson(v.recognition);
    jv["ghost_faces"] = v.ghost_faces;
    jv["unexplained_faces"] = v.unexplained_faces;
    jv["failures"] = v.failures;
    jv["timings_ms"] = {{"capture", v.timings.capture_ms},   {"reconstruct", v.timings.reconstruct_ms},
                        {"project", v.timings.project_ms},   {"classify", v.timings.classify_ms},
                        {"update", v.timings.update_ms},     {"recognise", v.timings.recognise_ms},
                        {"pipeline", v.timings.pipeline_ms}};
    if (v.planned) jv["planned"] = plannedJson(*v.planned);
    j["views"].push_back(jv);
  }
  return j.dump(2);
}

std::string toJson(const PlannedView& planned) { return plannedJson(planned).dump(); }

namespace {

// The recogniser's seeds are a stream of their own, apart from the sensor's (one seed per view):
// view k draws with mix(scenario seed, kRecognizerSeedStream + k).
constexpr std::uint64_t kRecognizerSeedStream = 1000;
// The encoder noise of view k: mix(scenario seed, kPoseSeedStream + k).
constexpr std::uint64_t kPoseSeedStream = 2000;

// What one view of a run produces, step by step, until it becomes the ViewResult.
struct ViewStep {
  ViewStep(const ViewSpec& s, std::uint32_t k, std::string c) : spec(s), index(k), ctx(std::move(c)) {}
  const ViewSpec& spec;
  std::uint32_t index;
  std::string ctx;  // "<scenario>: view k (label)", the prefix of every error
  ViewResult result;
  TruthScene truth;
  ReachedView reached;
  Eigen::Isometry3d T_true = Eigen::Isometry3d::Identity();      // the sensor captures from here
  Eigen::Isometry3d T_reported = Eigen::Isometry3d::Identity();  // facet is told this
  Capture cap;
  recon::ReconstructResult rr;
  brep::BRep world_before;
  ViewReport report;
  std::map<brep::FaceId, PixelVote> votes;           // owner of each current face (pixels)
  std::map<brep::FaceId, FaceOwner> before, after;  // attributed world faces around the update
};

// One run of a scenario through the pipeline: the simulated scene, the tracker, the recogniser and
// the ground truth's bookkeeping, carried from view to view.
class ScenarioRun {
 public:
  ScenarioRun(const Scenario& scenario, const RunParams& params, const brep::ObjectDatabase& database,
              SimulatedN10& sensor, ModelFrames& frames, const PoseErrorModel& pose_model, bool static_run)
      : scenario_(scenario), params_(params), database_(database), sensor_(sensor), frames_(frames), pose_model_(pose_model),
        static_run_(static_run), kind_(scenario.recognizer.value_or(params.recognizer)), robot_(detail::robotFor(params, scenario)),
        tracker_config_(trackerConfig(params, scenario, kind_)), tracker_(tracker_config_, database), recognizer_(params.oracle),
        table_(tableConfig(scenario.table)) {
    startScene();
    result_.name = static_run_ ? scenario_.name + "_static" : scenario_.name;
    result_.recognizer = kind_;
    result_.pose_error.level = poseErrorLevelName(pose_model_.params().level);
    if (const auto& he = pose_model_.handEye()) {
      result_.pose_error.runs = 1;
      result_.pose_error.hand_eye_translation_sum_mm = calib::translationErrorMm(he->T_flange_cam, pose_model_.trueFlangeCam());
      result_.pose_error.hand_eye_rotation_sum_deg = calib::rotationErrorDeg(he->T_flange_cam, pose_model_.trueFlangeCam());
    }
    remember();
    if (!params_.png_dir.empty()) {
      png_dir_ = params_.png_dir / result_.name;
      std::filesystem::create_directories(png_dir_);
    }
    scenario_seed_ = mix(params_.seed, std::hash<std::string>{}(scenario_.name) & 0xFFFFFFFFull);
    // The ground truth's bookkeeping of where each world face came from; the seed face is the table.
    for (const auto& f : tracker_.world().faces()) {
      if (f.working_surface) origins_[f.id] = PixelVote{FaceOwner{FaceOwner::Kind::kTable}, 1.0, 0};
    }
  }

  // Every view the source gives, then the final world and its bookkeeping.
  ScenarioResult run(detail::ViewSource& source) {
    for (std::size_t k = 0;; ++k) {
      const std::optional<detail::NextView> next = source.next(k, soFar());
      if (!next) break;
      view(k, *next);
      source.taken(soFar());
    }
    result_.stopped = source.stopReason();
    result_.world = tracker_.world();
    result_.world_origins = attributedOnly(origins_);
    result_.final_hypotheses = hypotheses_;
    return std::move(result_);
  }

 private:
  detail::RunSoFar soFar() const { return {tracker_, hypotheses_, kind_, result_.views}; }

  static TrackerConfig trackerConfig(const RunParams& params, const Scenario& scenario, RecognizerKind kind) {
    TrackerConfig tc;
    tc.recognize = kind == RecognizerKind::kFacet;
    tc.recognizer = params.recog;
    tc.sensor = params.sensor.sensor;
    tc.change = params.change;
    tc.update = params.update;
    tc.working_surface = tableFace(scenario.table);
    tc.projector = params.projector;
    tc.registration.enabled = params.registration;
    return tc;
  }

  // The scene before the first view; the static run starts from the final one (no arm).
  void startScene() {
    state_ = initialState(scenario_, database_);  // stacked objects at their supports' tops
    if (!static_run_) return;
    for (const auto& v : scenario_.views) {
      state_.arm.reset();
      for (const auto& c : v.changes) applyChange(state_, c, database_);
    }
    state_.arm.reset();
  }

  // Every placement ever there, for the recogniser and the reports.
  void remember() {
    std::vector<PlacedObject>& history = result_.history;
    for (const auto& o : state_.objects) {
      bool known = false;
      for (const auto& h : history) known = known || (h.object == o.id && h.version == o.version);
      if (!known) history.push_back(place(o, database_));
    }
  }

  // One view: the scene changes, the arm moves, the sensor captures, the pipeline integrates the
  // reconstruction (with kFacet, its recogniser stage looks at the new world); then the truth judges
  // it, the oracle (kOracle) looks at the new world, and the truth scores the hypotheses.
  void view(std::size_t k, const detail::NextView& next) {
    const ViewSpec& spec = next.spec;
    ViewStep v(spec, static_cast<std::uint32_t>(k), fmt::format("{}: view {} ({})", scenario_.name, k, spec.label));
    v.result.label = spec.label;
    v.result.view = v.index;
    v.result.planned = next.planned;
    if (!static_run_) changeScene(v);
    v.truth = buildTruth(state_, database_);
    v.reached = spec.q_rad ? viewFromJoints(robot_, *spec.q_rad) : reachView(robot_, *spec.eye, *spec.target, v.ctx);
    // Eye + target and joint-space views alike end as joint angles; the robot reports its own pose for them.
    const PoseErrorModel::Poses poses = pose_model_.poses(robot_.T_world_base, v.reached.q_rad, mix(scenario_seed_, kPoseSeedStream + k));
    v.T_true = poses.T_world_cam_true;
    v.T_reported = poses.T_world_cam_reported;
    v.result.T_world_cam = v.T_reported;
    v.result.T_world_cam_true = v.T_true;
    v.result.q_rad = v.reached.q_rad;
    result_.pose_error.reported.add(v.T_true, v.T_reported);
    captureAndReconstruct(v);
    integrate(v);
    attributeFaces(v);
    checkExpectations(v);
    if (!png_dir_.empty()) writePictures(v);
    if (kind_ == RecognizerKind::kOracle) {
      const auto t = Clock::now();
      hypotheses_ = recognizer_.recognise(tracker_.world(), result_.history, params_.change.eta,
                                          mix(scenario_seed_, kRecognizerSeedStream + k));
      v.result.timings.recognise_ms = msSince(t);
    } else {
      hypotheses_ = recog::hypothesesOf(v.report.recognitions);
      v.result.timings.recognise_ms = v.report.timings.recognize_ms;
    }
    v.result.recognition = scoreRecognition(hypotheses_, v.truth.objects, tracker_.world(), params_.change.eta, frames_,
                                            v.result.recognitions);
    result_.views.push_back(std::move(v.result));
    result_.present = v.truth.objects;  // the last view's are the final scene's
  }

  // The view's changes to the scene (the arm is there for one view only).
  void changeScene(const ViewStep& v) {
    state_.arm.reset();
    for (const auto& c : v.spec.changes) {
      try {
        applyChange(state_, c, database_);
      } catch (const Error& e) {
        throw Error(fmt::format("{}: {}", v.ctx, e.what()));
      }
    }
    remember();
  }

  // The simulated N10's cloud of the true scene, and the current B-Rep reconstructed from it.
  void captureAndReconstruct(ViewStep& v) {
    auto t = Clock::now();
    v.cap = sensor_.capture(v.truth.brep, v.T_true, mix(scenario_seed_, v.index));
    v.result.timings.capture_ms = msSince(t);
    v.result.cloud_points = v.cap.measured;
    t = Clock::now();
    try {
      v.rr = recon::reconstruct(v.cap.cloud, params_.recon, table_, v.T_reported);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: reconstruction: {}", v.ctx, e.what()));
    }
    v.result.timings.reconstruct_ms = msSince(t);
    v.result.current_faces = v.rr.brep.faces().size();
  }

  // The tracker's step (project, classify, update; recognise with kFacet) with the last view's
  // hypotheses (the oracle's given, the stage's kept by the tracker), and its figures.
  void integrate(ViewStep& v) {
    ViewResult& vr = v.result;
    v.world_before = tracker_.world();
    vr.world_faces_before = v.world_before.faces().size();
    vr.hypotheses = hypotheses_.size();
    try {
      // With kFacet the tracker deletes by its own stage's hypotheses of the last view (hypotheses_ too).
      const std::vector<update::Hypothesis> given =
          kind_ == RecognizerKind::kOracle ? hypotheses_ : std::vector<update::Hypothesis>{};
      // With the cloud, so that the classifier reads the measured depth as the world faces' evidence.
      v.report = tracker_.integrate(v.rr.brep, v.cap.cloud, v.T_reported, given);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: {}", v.ctx, e.what()));
    }
    result_.pose_error.integrated.add(v.T_true, v.report.registration.T_world_cam);
    vr.T_world_cam_integrated = v.report.registration.T_world_cam;
    vr.timings.project_ms = v.report.timings.project_ms;
    vr.timings.classify_ms = v.report.timings.classify_ms;
    vr.timings.update_ms = v.report.timings.update_ms;
    vr.timings.pipeline_ms = vr.timings.reconstruct_ms + v.report.timings.total_ms;
    vr.world_faces_after = tracker_.world().faces().size();
    vr.added = v.report.changes.added;
    vr.validated = v.report.changes.validated;
    vr.removed = v.report.changes.removed;
    vr.occluded = v.report.changes.occluded;
    vr.deleted = v.report.update.deleted.size();
    vr.update = v.report.update;
  }

  // Ground truth, by the bookkeeping: who made each current face, where each world face came from,
  // which deletions were false, and the owners the reports name.
  void attributeFaces(ViewStep& v) {
    ViewResult& vr = v.result;
    const brep::BRep& world_after = tracker_.world();
    v.votes = voteOwners(v.rr.labels, v.cap.truth, v.truth.owner);
    for (auto& [g, vote] : v.votes) {
      if (vote.owner.kind == FaceOwner::Kind::kArm) vote.owner.version = vr.view;  // an arm is there for one view
    }
    v.before = attributedOnly(origins_);
    judgeDeletions(v.report.update, v.world_before, origins_, v.report.changes.added, v.votes, state_, vr.view, result_.history, vr);
    vr.cross_owner_merges = crossOwnerMerges(v.report, origins_, v.votes);
    carryOrigins(origins_, v.world_before, world_after, tracker_.lastCurrent(), v.report, v.votes);
    v.after = attributedOnly(origins_);
    auto present = [&](const FaceOwner& o) { return presentIn(o, state_, vr.view); };
    for (auto id : vr.added) {
      const auto it = v.votes.find(id);
      vr.owners_current[id] = it != v.votes.end() && it->second.attributed() ? reportName(it->second.owner, present(it->second.owner)) : "?";
    }
    const auto owner_before = [&](brep::FaceId id) {
      return v.before.contains(id) ? reportName(v.before.at(id), present(v.before.at(id))) : "?";
    };
    for (const auto* set : {&vr.validated, &vr.removed, &vr.occluded}) {
      for (auto id : *set) vr.owners_world[id] = owner_before(id);
    }
    for (const auto& d : vr.update.deleted) vr.owners_world[d.face] = owner_before(d.face);
    for (const auto& f : world_after.faces()) {
      const auto it = v.after.find(f.id);
      if (it == v.after.end()) ++vr.unexplained_faces;
      else if (!present(it->second)) ++vr.ghost_faces;
    }
  }

  // The view's expectations, against the tallies.
  void checkExpectations(ViewStep& v) {
    ViewResult& vr = v.result;
    vr.tally = tallyOwners(v.world_before, tracker_.world(), tracker_.lastWorldProjection(), v.report.changes, v.before,
                           v.after, v.votes);
    vr.failures = checkExpectation(v.spec.expect, vr.tally);
    if (v.spec.expect.nothing_removed && !vr.removed.empty()) {
      std::string who;
      for (auto id : vr.removed) who += fmt::format(" {}({})", id, vr.owners_world[id]);
      vr.failures.push_back(fmt::format("expected R empty, it holds{}", who));
    }
  }

  // Pictures of the view: the world before and after, the classification overlay, the cloud, and
  // the current and updated B-Reps.
  void writePictures(const ViewStep& v) {
    const std::string stem = fmt::format("{}_{}", v.index, v.spec.label);
    const auto& limits = tracker_config_.sensor.limits;
    const Eigen::Isometry3d& T = v.report.registration.T_world_cam;  // where facet believes the camera was: after registration
    const brep::BRep& world_after = tracker_.world();
    const gpu::Projection pw = sensor_.render(v.world_before, T, limits);
    const gpu::Projection pc = sensor_.render(tracker_.lastCurrent(), T, limits);
    writeFacesPng(pw, png_dir_ / (stem + "_world_before.png"));
    writeFacesPng(sensor_.render(world_after, T, limits), png_dir_ / (stem + "_world_after.png"));
    change::writeOverlayPng(v.report.changes, pw, pc, png_dir_ / (stem + "_overlay.png"));
    writeCloudPng(v.cap.cloud, png_dir_ / (stem + "_cloud.png"));
    brep::save(tracker_.lastCurrent(), png_dir_ / (stem + "_current.json"));
    brep::save(world_after, png_dir_ / (stem + "_world_after.json"));
  }

  const Scenario& scenario_;
  const RunParams& params_;
  const brep::ObjectDatabase& database_;
  SimulatedN10& sensor_;
  ModelFrames& frames_;
  const PoseErrorModel& pose_model_;
  const bool static_run_;
  const RecognizerKind kind_;
  const RobotSetup robot_;
  const TrackerConfig tracker_config_;
  SceneTracker tracker_;
  SimulatedRecognizer recognizer_;
  const recon::TableConfig table_;
  SceneState state_;
  ScenarioResult result_;
  std::vector<update::Hypothesis> hypotheses_;  // the recogniser's (either kind), from the last view
  std::filesystem::path png_dir_;
  std::uint64_t scenario_seed_ = 0;
  Origins origins_;
};

// The scenario's own views, in order.
class ListedViews : public detail::ViewSource {
 public:
  explicit ListedViews(const Scenario& scenario) : scenario_(scenario) {}
  std::optional<detail::NextView> next(std::size_t k, const detail::RunSoFar&) override {
    if (k >= scenario_.views.size()) return std::nullopt;
    return detail::NextView{scenario_.views[k], std::nullopt};
  }

 private:
  const Scenario& scenario_;
};

// The run's robot errors (PoseErrorModel) draw from mix(run seed, kPoseModelSeedStream).
constexpr std::uint64_t kPoseModelSeedStream = 3000;

// A planned scenario's later views are the planner's: a fixed run cannot take them.
void requireFixedViews(const Scenario& scenario) {
  if (scenario.mode == ViewMode::kFixed) return;
  throw Error(fmt::format("scenario {}: mode '{}': the views after the first are the view planner's; run it with "
                          "`facet explore` (Runner::explore), not `facet run`",
                          scenario.name, viewModeName(scenario.mode)),
              ErrorCode::kInvalidArgument);
}

}  // namespace

detail::RunnerImplBase::RunnerImplBase(RunParams p, brep::ObjectDatabase db)
    : params(std::move(p)), database(std::move(db)), sensor(params.sensor, params.projector) {}

ScenarioResult detail::RunnerImplBase::run(const Scenario& scenario, bool static_run, ViewSource& source) {
  const PoseErrorModel& pose_model = poseModel(scenario.pose_error.value_or(params.pose_error), robotFor(params, scenario));
  return ScenarioRun(scenario, params, database, sensor, frames, pose_model, static_run).run(source);
}

const PoseErrorModel& detail::RunnerImplBase::poseModel(const PoseErrorParams& p, const RobotSetup& robot) {
  // Everything that changes the model is in the key; the base pose is not (it is known exactly).
  std::string key = fmt::format("{}|{}|{}|{}|{}|{}|{}|{}|{}|", params.seed, static_cast<int>(p.level), p.scale, p.joint_sigma_deg,
                                p.dh_length_sigma_m, p.dh_angle_sigma_deg, p.calibrate_hand_eye, p.hand_eye_views, p.hand_eye_dot_sigma_px);
  for (const auto& j : robot.robot.joints)
    key += fmt::format("{},{},{},{},{},{};", j.a_m, j.d_m, j.alpha_rad, j.theta_offset_rad, j.q_min_rad, j.q_max_rad);
  for (Eigen::Index k = 0; k < 16; ++k) key += fmt::format("{},", robot.T_flange_cam.matrix()(k));
  if (const auto it = pose_models.find(key); it != pose_models.end()) return it->second;
  return pose_models.emplace(key, PoseErrorModel(robot.robot, robot.T_flange_cam, p, mix(params.seed, kPoseModelSeedStream))).first->second;
}

Runner::Runner(RunParams params, brep::ObjectDatabase database)
    : impl_(std::make_unique<Impl>(std::move(params), std::move(database))) {}
Runner::~Runner() = default;
Runner::Runner(Runner&&) noexcept = default;
Runner& Runner::operator=(Runner&&) noexcept = default;
RunParams& Runner::params() { return impl_->params; }
const brep::ObjectDatabase& Runner::database() const { return impl_->database; }
std::string Runner::deviceName() const { return impl_->sensor.deviceName(); }

ScenarioResult Runner::run(const Scenario& scenario) {
  requireFixedViews(scenario);
  ListedViews views(scenario);
  return impl_->run(scenario, false, views);
}

ScenarioResult Runner::runStatic(const Scenario& scenario) {
  requireFixedViews(scenario);
  ListedViews views(scenario);
  return impl_->run(scenario, true, views);
}

Comparison& Comparison::operator+=(const Comparison& o) {
  dynamic_faces += o.dynamic_faces;
  static_faces += o.static_faces;
  matched_dynamic += o.matched_dynamic;
  matched_static += o.matched_static;
  unmatched_dynamic += o.unmatched_dynamic;
  unmatched_static += o.unmatched_static;
  residual += o.residual;
  residual_dynamic += o.residual_dynamic;
  residual_static += o.residual_static;
  ghost_faces += o.ghost_faces;
  missing_faces += o.missing_faces;
  unexplained_faces += o.unexplained_faces;
  false_removals += o.false_removals;
  unrecorded_deletions += o.unrecorded_deletions;
  found_dynamic += o.found_dynamic;
  found_static += o.found_static;
  their_dynamic_residual += o.their_dynamic_residual;
  their_dynamic_missing += o.their_dynamic_missing;
  our_dynamic_residual += o.our_dynamic_residual;
  our_dynamic_missing += o.our_dynamic_missing;
  their_own_residual += o.their_own_residual;
  their_own_missing += o.their_own_missing;
  their_found_dynamic += o.their_found_dynamic;
  their_found_static += o.their_found_static;
  notes.insert(notes.end(), o.notes.begin(), o.notes.end());
  return *this;
}

namespace {

// compare's steps over one dynamic run, its static run and η; each adds its counts and notes to `c`.
struct Comparer {
  const ScenarioResult& dyn;
  const ScenarioResult& stat;
  const change::CorrespondenceParams& eta;
  Comparison c;

  struct SideCounts {
    std::size_t matched = 0, unmatched = 0, residual = 0;
  };

  // The working surface is known (paper 3.2); a present object's face is f(h) of a validated hypothesis.
  bool explained(const brep::Face& f, const brep::BRep& b) const {
    if (f.working_surface) return true;
    for (const auto& p : dyn.present) {
      if (matchesAny(f, b, p.faces_world, eta)) return true;
    }
    return false;
  }

  // Notes name a face's owner by the bookkeeping of the run that made it.
  std::string describe(const char* side, const brep::Face& f, const ScenarioResult& run) const {
    const auto it = run.world_origins.find(f.id);
    const std::string owner = it == run.world_origins.end() ? "no single owner (mixed or unrecorded)" : placementName(it->second, run.history);
    return fmt::format("{} face {} ({:.4f} m², normal ({:.2f}, {:.2f}, {:.2f}), centroid ({:.3f}, {:.3f}, {:.3f})): {}", side,
                       f.id, f.area_m2, f.plane.normal.x(), f.plane.normal.y(), f.plane.normal.z(), f.centroid.x(),
                       f.centroid.y(), f.centroid.z(), owner);
  }

  // The paper's metric (section 4.1) for one run's world: η-matches in the other world, and the
  // residual, the unmatched faces that neither the table nor a validated hypothesis (the present
  // objects at their true poses) explains. It is what is measured, so η stays.
  SideCounts matchSide(const char* side, const ScenarioResult& run, const brep::BRep& other) {
    SideCounts n;
    const brep::BRep& b = run.world;
    for (const auto& f : b.faces()) {
      if (matchesAny(f, b, other, eta)) {
        ++n.matched;
      } else {
        ++n.unmatched;
        if (!explained(f, b)) {
          ++n.residual;
          c.notes.push_back(fmt::format("{}: residual {}", dyn.name, describe(side, f, run)));
        }
      }
    }
    return n;
  }

  void matchWorlds() {
    const SideCounts d = matchSide("dynamic", dyn, stat.world);
    const SideCounts s = matchSide("static", stat, dyn.world);
    c.matched_dynamic = d.matched;
    c.unmatched_dynamic = d.unmatched;
    c.residual_dynamic = d.residual;
    c.matched_static = s.matched;
    c.unmatched_static = s.unmatched;
    c.residual_static = s.residual;
    c.residual = c.residual_dynamic + c.residual_static;
  }

  // Against the truth, by the bookkeeping: ghosts (dynamic faces of things not in the final scene;
  // the static run's scene has no arm, so the arm's faces are ghosts) and faces of no single owner.
  void judgeOwners() {
    for (const auto& f : dyn.world.faces()) {
      const auto it = dyn.world_origins.find(f.id);
      if (it == dyn.world_origins.end()) {
        ++c.unexplained_faces;
        c.notes.push_back(fmt::format("{}: unattributed {}", dyn.name, describe("dynamic", f, dyn)));
      } else if (!inFinalScene(it->second, dyn.present)) {
        ++c.ghost_faces;
        c.notes.push_back(fmt::format("{}: ghost {}", dyn.name, describe("dynamic", f, dyn)));
      }
    }
  }

  // The false removals of every view of the dynamic run, and the deletions nobody could judge.
  void listDeletions() {
    for (const auto& v : dyn.views) {
      for (const auto& fr : v.false_removals) {
        ++c.false_removals;
        c.notes.push_back(fmt::format("{}: false removal in view {} ({}): world face {} of {}: {:.4f} m², rule {}{}", dyn.name,
                                      v.view, v.label, fr.face, fr.owner, fr.area_m2, fr.rule,
                                      fr.share < kOwnerPixelShareMin ? fmt::format(", owner of {:.0f} % of its pixels", 100 * fr.share) : ""));
      }
      c.unrecorded_deletions += v.unrecorded_deletions.size();
      for (brep::FaceId id : v.unrecorded_deletions)
        c.notes.push_back(fmt::format("{}: deletion in view {} ({}) of world face {} without an origin record: not judged", dyn.name,
                                      v.view, v.label, id));
    }
  }

  // Missing faces are η between the worlds, like the residual (the paper's kind of comparison): a face
  // the dynamic world lacks has no origin record to look up. On the way, the faces of the truth each
  // world found, which need no reference.
  void findMissingFaces() {
    const brep::BRep& D = dyn.world;
    const brep::BRep& S = stat.world;
    for (const auto& p : dyn.present) {
      for (const auto& g : p.faces_world.faces()) {
        bool in_static = false, in_dynamic = false;
        for (const auto& f : S.faces()) in_static = in_static || (maybe(f, g, eta) && change::correspond(f, S, g, p.faces_world, eta));
        for (const auto& f : D.faces()) in_dynamic = in_dynamic || (maybe(f, g, eta) && change::correspond(f, D, g, p.faces_world, eta));
        c.found_static += in_static ? 1 : 0;
        c.found_dynamic += in_dynamic ? 1 : 0;
        if (in_static && !in_dynamic) {
          ++c.missing_faces;
          c.notes.push_back(fmt::format("{}: missing face {} of {} ({}, {:.4f} m²): in the static run, not in the dynamic one",
                                        dyn.name, g.id, p.object, p.model, g.area_m2));
        }
      }
    }
  }
};

}  // namespace

Comparison compare(const ScenarioResult& dyn, const ScenarioResult& stat, const change::CorrespondenceParams& eta) {
  Comparer cmp{dyn, stat, eta, {}};
  cmp.c.dynamic_faces = dyn.world.faces().size();
  cmp.c.static_faces = stat.world.faces().size();
  cmp.matchWorlds();
  cmp.judgeOwners();
  cmp.listDeletions();
  cmp.findMissingFaces();
  return cmp.c;
}

Percentiles percentiles(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) {
    const std::size_t i = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1;
    return v[std::min(v.size() - 1, i)];
  };
  const std::size_t n = v.size();
  const double median = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  return {median, at(0.95)};
}

namespace {

nlohmann::json comparisonJson(const Comparison& c) {
  return {{"dynamic_faces", c.dynamic_faces},         {"static_faces", c.static_faces},
          {"matched_dynamic", c.matched_dynamic},     {"matched_static", c.matched_static},
          {"unmatched_dynamic", c.unmatched_dynamic}, {"unmatched_static", c.unmatched_static},
          {"residual", c.residual},                   {"residual_dynamic", c.residual_dynamic},
          {"residual_static", c.residual_static},     {"ghost_faces", c.ghost_faces},
          {"missing_faces", c.missing_faces},         {"unexplained_faces", c.unexplained_faces},
          {"false_removals", c.false_removals},       {"unrecorded_deletions", c.unrecorded_deletions},
          {"found_dynamic", c.found_dynamic},
          {"found_static", c.found_static},           {"their_dynamic_residual", c.their_dynamic_residual},
          {"their_dynamic_missing", c.their_dynamic_missing}, {"our_dynamic_residual", c.our_dynamic_residual},
          {"our_dynamic_missing", c.our_dynamic_missing}, {"their_found_dynamic", c.their_found_dynamic},
          {"their_found_static", c.their_found_static},   {"their_own_residual", c.their_own_residual},
          {"their_own_missing", c.their_own_missing}};
}

nlohmann::json timingsJson(const std::map<std::string, std::vector<double>>& stage_ms) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [stage, v] : stage_ms) {
    const Percentiles p = percentiles(v);
    j[stage] = {{"median", p.median}, {"p95", p.p95}, {"views", v.size()}};
  }
  return j;
}

// Views used and views until recognised over the runs that finished.
nlohmann::json viewsJson(const EvaluationResult& e) {
  std::vector<double> used, until;
  std::size_t never = 0;
  for (const auto& r : e.runs) {
    if (!r.error.empty()) continue;
    used.push_back(static_cast<double>(r.views));
    if (r.views_until_recognised) until.push_back(static_cast<double>(*r.views_until_recognised));
    else ++never;
  }
  const Percentiles u = percentiles(used), r = percentiles(until);
  return {{"used", {{"median", u.median}, {"p95", u.p95}, {"sum", std::accumulate(used.begin(), used.end(), 0.0)}}},
          {"until_recognised", {{"median", r.median}, {"p95", r.p95}, {"runs", until.size()}, {"never", never}}}};
}

}  // namespace

std::string EvaluationResult::toJson() const {
  nlohmann::json j;
  j["format"] = "facet.eval/1";
  j["protocol"] = protocol;
  j["views"] = viewsJson(*this);
  j["seeds"] = seeds;
  j["sensor"] = sensor;
  j["failed_runs"] = errors;
  j["recognizer"] = std::string(recognizerName(recognizer));
  std::map<std::string, Comparison> per_scene;
  std::map<std::string, RecognitionScore> per_scene_recognition;
  std::map<std::string, PoseErrorSummary> per_scene_pose;
  std::map<std::string, nlohmann::json> per_seed;
  for (const auto& r : runs) {
    per_scene[r.scene] += r.comparison;
    per_scene_recognition[r.scene] += r.recognition;
    per_scene_pose[r.scene] += r.pose_error;
    nlohmann::json one = comparisonJson(r.comparison);
    one["recognition"] = recognitionJson(r.recognition);
    one["seed"] = r.seed;
    one["seconds"] = r.seconds;
    one["views"] = r.views;
    one["views_until_recognised"] = r.views_until_recognised ? nlohmann::json(*r.views_until_recognised) : nlohmann::json(nullptr);
    one["pose_error"] = poseErrorJson(r.pose_error);
    if (!r.error.empty()) one["error"] = r.error;
    per_seed[r.scene].push_back(one);
  }
  j["scenes"] = nlohmann::json::object();
  for (const auto& [name, c] : per_scene) {
    nlohmann::json js = comparisonJson(c);
    js["recognition"] = recognitionJson(per_scene_recognition[name]);
    js["pose_error"] = poseErrorJson(per_scene_pose[name]);
    js["per_seed"] = per_seed[name];
    j["scenes"][name] = js;
  }
  j["total"] = comparisonJson(total);
  j["recognition"] = recognitionJson(recognition);
  j["pose_error"] = poseErrorJson(pose_error);
  nlohmann::json mean = nlohmann::json::object();
  const nlohmann::json totals = comparisonJson(total);
  for (auto it = totals.begin(); it != totals.end(); ++it)
    mean[it.key()] = seeds ? it->get<double>() / static_cast<double>(seeds) : 0.0;
  j["mean_per_seed"] = mean;
  j["timings_ms"] = timingsJson(stage_ms);
  j["notes"] = total.notes;
  return j.dump(2) + "\n";
}

std::span<const PaperRow> paperRows() {
  static const PaperRow kRows[] = {
      {"faces, dynamic / static", "126 / 120", "dynamic_faces", &Comparison::dynamic_faces, "static_faces", &Comparison::static_faces},
      {"faces with an eta-match in the other", "97 / 98", "matched_dynamic", &Comparison::matched_dynamic, "matched_static",
       &Comparison::matched_static},
      {"faces without one", "29 / 28", "unmatched_dynamic", &Comparison::unmatched_dynamic, "unmatched_static",
       &Comparison::unmatched_static},
      {"left after the validated hypotheses", "1", "residual", &Comparison::residual},
      {"ghost faces (objects/arm no longer there)", "n/a", "ghost_faces", &Comparison::ghost_faces},
      {"missing faces (static has them, dynamic not)", "n/a", "missing_faces", &Comparison::missing_faces},
      {"false removals (unchanged faces deleted)", "n/a", "false_removals", &Comparison::false_removals},
      {"faces of present objects found, dyn. / static", "n/a", "found_dynamic", &Comparison::found_dynamic, "found_static",
       &Comparison::found_static}};
  return kRows;
}

std::vector<std::string> evaluationFailures(const EvaluationResult& e) {
  std::vector<std::string> out;
  const std::string who = fmt::format("{} ({})", e.protocol, recognizerName(e.recognizer));
  if (e.errors > 0) {
    std::string first;
    for (const auto& r : e.runs) {
      if (!r.error.empty()) {
        first = fmt::format("{} seed {}: {}", r.scene, r.seed, r.error);
        break;
      }
    }
    out.push_back(fmt::format("{}: {} run{} failed (first: {})", who, e.errors, e.errors == 1 ? "" : "s", first));
  }
  if (e.total.false_removals > 0)
    out.push_back(fmt::format("{}: {} false removal{}", who, e.total.false_removals, e.total.false_removals == 1 ? "" : "s"));
  if (e.total.unrecorded_deletions > 0)
    out.push_back(fmt::format("{}: {} deletion{} without an origin record", who, e.total.unrecorded_deletions,
                              e.total.unrecorded_deletions == 1 ? "" : "s"));
  return out;
}

EvaluationVerdict evaluationVerdict(const EvaluationResult& e) {
  if (!evaluationFailures(e).empty()) return EvaluationVerdict::kFail;
  return e.total.residual == 0 && e.total.ghost_faces == 0 ? EvaluationVerdict::kPass : EvaluationVerdict::kGoal;
}

const char* toString(EvaluationVerdict verdict) {
  switch (verdict) {
    case EvaluationVerdict::kPass: return "PASS";
    case EvaluationVerdict::kGoal: return "GOAL";
    case EvaluationVerdict::kFail: return "FAIL";
  }
  return "?";
}

std::string detail::paperCell(const PaperRow& row, const EvaluationResult& e, const char* sep, const char* suffix) {
  const auto meanPerSeed = [](const EvaluationResult& r, std::size_t v) { return static_cast<double>(v) / static_cast<double>(r.seeds ? r.seeds : 1); };
  const Comparison& t = e.total;
  if (row.figure_static) return fmt::format("{:.1f} / {:.1f}", meanPerSeed(e, t.*row.figure), meanPerSeed(e, t.*row.figure_static));
  return fmt::format("{:.1f}{}({}{})", meanPerSeed(e, t.*row.figure), sep, t.*row.figure, suffix);
}

std::string paperTable(const EvaluationResult& r) {
  std::string s;
  s += fmt::format("{:<44} {:>11}   {}\n", "", "paper", fmt::format("ours (mean of {} seed{})", r.seeds, r.seeds == 1 ? "" : "s"));
  for (const PaperRow& row : paperRows()) s += fmt::format("{:<44} {:>11}   {}\n", row.label, row.paper, detail::paperCell(row, r, "  ", " in all runs"));
  s += fmt::format("recognition ({}) over every view of the dynamic runs: {}\n", recognizerName(r.recognizer), describeRecognition(r.recognition));
  return s;
}

std::string paperTable(const EvaluationResult& r, const EvaluationResult& o) {
  const std::string a(recognizerName(r.recognizer)), b(recognizerName(o.recognizer));
  std::string s;
  s += fmt::format("{:<44} {:>11}   {:>15}   {:>15}\n", fmt::format("mean of {} seed{} (all runs)", r.seeds, r.seeds == 1 ? "" : "s"),
                   "paper", "recognizer " + a, "recognizer " + b);
  for (const PaperRow& row : paperRows()) {
    s += fmt::format("{:<44} {:>11}   {:>15}   {:>15}\n", row.label, row.paper, detail::paperCell(row, r, " ", ""), detail::paperCell(row, o, " ", ""));
  }
  s += fmt::format("{:<44} {:>11}   {:>15}   {:>15}\n", "failed runs", "", r.errors, o.errors);
  s += fmt::format("recognition over every view of the dynamic runs:\n");
  for (const EvaluationResult* e : {&r, &o}) s += fmt::format("  {:<8} {}\n", recognizerName(e->recognizer), describeRecognition(e->recognition));
  return s;
}

std::filesystem::path defaultCalibDir() {
  return paths::findShipped("FACET_CALIB_DIR", "calib", "ensenso_n10.json");
}

std::filesystem::path simSensorPath(const std::filesystem::path& calib_dir, const std::string& sim_sensor) {
  const bool is_path = sim_sensor.find('/') != std::string::npos || std::filesystem::path(sim_sensor).extension() == ".json";
  return is_path ? std::filesystem::path(sim_sensor) : calib_dir / ("sim_" + sim_sensor + ".json");
}

RunParams loadRunParams(const std::filesystem::path& calib_dir, const std::string& sim_sensor) {
  RunParams p;
  const std::filesystem::path file = simSensorPath(calib_dir, sim_sensor);
  if (std::filesystem::exists(file)) {
    p.sensor = loadSimSensorConfig(file);
  } else if (sim_sensor != "n10") {  // the N10 falls back to its nominal values; a sensor asked for must be there
    throw Error(fmt::format("simulated sensor '{}': no file {}", sim_sensor, file.string()));
  }
  p.robot = loadRobotSetup(calib_dir);
  return p;
}

brep::ObjectDatabase loadDatabase(const std::filesystem::path& data_dir) {
  if (std::filesystem::exists(data_dir / "objects" / "index.json")) return brep::ObjectDatabase::load(data_dir / "objects");
  return builtinObjects();
}

std::vector<Scenario> evaluationScenes(const std::filesystem::path& data_dir, const brep::ObjectDatabase& database,
                                       int count) {
  std::vector<Scenario> out;
  for (int i = 0; i < count; ++i) {
    const auto path = data_dir / "scenarios" / fmt::format("eval_{}.json", i + 1);
    out.push_back(std::filesystem::exists(path) ? loadScenario(path)
                                                : evaluationScene(i % 5, database, static_cast<std::uint64_t>(i + 1)));
  }
  return out;
}

namespace {

// The evaluation's stage times: every view of both runs; the planner's time of the planned views.
void collectTimings(const ScenarioResult& run, std::map<std::string, std::vector<double>>& stage_ms) {
  for (const auto& v : run.views) {
    stage_ms["capture"].push_back(v.timings.capture_ms);
    stage_ms["reconstruct"].push_back(v.timings.reconstruct_ms);
    stage_ms["project"].push_back(v.timings.project_ms);
    stage_ms["classify"].push_back(v.timings.classify_ms);
    stage_ms["update"].push_back(v.timings.update_ms);
    stage_ms["recognise"].push_back(v.timings.recognise_ms);
    stage_ms["pipeline"].push_back(v.timings.pipeline_ms);
    if (v.planned && !v.planned->random) stage_ms["plan"].push_back(v.planned->planMs());
  }
}

std::filesystem::path worldFile(const std::filesystem::path& dir, const std::string& scene, std::uint64_t seed, const char* run) {
  return dir / fmt::format("{}_seed{}_{}.json", scene, seed, run);
}

// The η-based figures of a dynamic world against a static one; `origins` names the dynamic world's
// owners where known (another revision's worlds have none: their face IDs are theirs).
Comparison compareWorlds(const ScenarioResult& run, const brep::BRep& dynamic_world, const std::map<brep::FaceId, FaceOwner>& origins,
                         const brep::BRep& static_world, const change::CorrespondenceParams& eta) {
  ScenarioResult d, s;
  d.name = s.name = run.name;
  d.present = s.present = run.present;
  d.history = s.history = run.history;
  d.world = dynamic_world;
  d.world_origins = origins;
  s.world = static_world;
  return compare(d, s, eta);
}

// Saves the run's final worlds, and compares them with another revision's worlds of the same run:
// each revision's dynamic world against the other's static one, so that both are judged against the
// same reference (the static run is a reference only as good as the revision that made it).
void exchangeWorlds(const EvaluationWorlds& worlds, const std::string& scene, std::uint64_t seed, const ScenarioResult& dyn,
                    const ScenarioResult& stat, const change::CorrespondenceParams& eta, Comparison& c) {
  if (!worlds.save_dir.empty()) {
    std::filesystem::create_directories(worlds.save_dir);
    brep::save(dyn.world, worldFile(worlds.save_dir, scene, seed, "dynamic"));
    brep::save(stat.world, worldFile(worlds.save_dir, scene, seed, "static"));
  }
  if (worlds.against_dir.empty()) return;
  const brep::BRep their_dynamic = brep::load(worldFile(worlds.against_dir, scene, seed, "dynamic"));
  const brep::BRep their_static = brep::load(worldFile(worlds.against_dir, scene, seed, "static"));
  const Comparison theirs = compareWorlds(dyn, their_dynamic, {}, stat.world, eta);
  const Comparison ours = compareWorlds(dyn, dyn.world, dyn.world_origins, their_static, eta);
  const Comparison their_own = compareWorlds(dyn, their_dynamic, {}, their_static, eta);
  c.their_own_residual = their_own.residual;
  c.their_own_missing = their_own.missing_faces;
  c.their_dynamic_residual = theirs.residual;
  c.their_dynamic_missing = theirs.missing_faces;
  c.their_found_dynamic = theirs.found_dynamic;
  c.our_dynamic_residual = ours.residual;
  c.our_dynamic_missing = ours.missing_faces;
  c.their_found_static = ours.found_static;
}

// A run that threw counts nothing but its note.
void recordFailure(EvaluationResult& out, SceneEvaluation& e, const std::string& what) {
  e.error = what;
  e.comparison.notes.push_back(fmt::format("seed {}: {}: run failed: {}", e.seed, e.scene, e.error));
  out.total.notes.push_back(e.comparison.notes.back());
  ++out.errors;
}

}  // namespace

EvaluationResult detail::evaluateWith(Runner& runner, const std::vector<Scenario>& scenes, const std::vector<std::uint64_t>& seeds,
                                      const RunPair& runs,
                                      const std::function<void(const SceneEvaluation&, std::size_t, std::size_t)>& progress,
                                      const EvaluationWorlds& worlds) {
  EvaluationResult out;
  out.seeds = seeds.size();
  out.sensor = runner.params().sensor.name;
  out.recognizer = runner.params().recognizer;
  const std::uint64_t saved_seed = runner.params().seed;
  const std::size_t total = scenes.size() * seeds.size();
  for (std::uint64_t seed : seeds) {
    for (const auto& scene : scenes) {
      const auto t0 = Clock::now();
      runner.params().seed = seed;
      SceneEvaluation e;
      e.scene = scene.name;
      e.seed = seed;
      std::pair<ScenarioResult, ScenarioResult> both;
      try {
        both = runs(scene);
      } catch (const Error& err) {
        recordFailure(out, e, err.what());
      }
      if (e.error.empty()) {
        const auto& [dyn, stat] = both;
        e.comparison = compare(dyn, stat, runner.params().change.eta);
        if (worlds.active()) exchangeWorlds(worlds, scene.name, seed, dyn, stat, runner.params().change.eta, e.comparison);
        e.recognition = dyn.recognition();
        e.views = dyn.views.size();
        e.views_until_recognised = viewsUntilRecognised(dyn, scene);
        e.pose_error = dyn.pose_error;
        out.pose_error += e.pose_error;
        for (auto& note : e.comparison.notes) note = fmt::format("seed {}: {}", seed, note);
        for (const auto* run : {&dyn, &stat}) collectTimings(*run, out.stage_ms);
        out.total += e.comparison;
        out.recognition += e.recognition;
      }
      e.seconds = msSince(t0) / 1000.0;
      out.runs.push_back(e);
      if (progress) progress(out.runs.back(), out.runs.size(), total);
    }
  }
  runner.params().seed = saved_seed;
  return out;
}

EvaluationResult evaluate(Runner& runner, const std::vector<Scenario>& scenes, const std::vector<std::uint64_t>& seeds,
                          const std::function<void(const SceneEvaluation&, std::size_t, std::size_t)>& progress,
                          const EvaluationWorlds& worlds) {
  if (!worlds.against_dir.empty()) {  // refused before the first run, not after it
    for (const auto& scene : scenes) {
      for (std::uint64_t seed : seeds) {
        for (const char* run : {"dynamic", "static"}) {
          const auto file = worldFile(worlds.against_dir, scene.name, seed, run);
          if (!std::filesystem::is_regular_file(file)) {
            throw Error(fmt::format("eval: {} is missing: --against needs the worlds of every scene and seed (--save-worlds)",
                                    file.string()),
                        ErrorCode::kInvalidFile);
          }
        }
      }
    }
  }
  const detail::RunPair fixed = [&](const Scenario& scene) { return std::pair{runner.run(scene), runner.runStatic(scene)}; };
  EvaluationResult out = detail::evaluateWith(runner, scenes, seeds, fixed, progress, worlds);
  out.protocol = "fixed";
  return out;
}

std::optional<std::size_t> viewsUntilRecognised(const ScenarioResult& run, const Scenario& scenario) {
  std::size_t last_change = 0;
  for (std::size_t k = 0; k < scenario.views.size(); ++k) {
    if (!scenario.views[k].changes.empty()) last_change = k;
  }
  for (std::size_t k = last_change; k < run.views.size(); ++k) {
    const RecognitionScore& r = run.views[k].recognition;
    if (r.found + r.found_early == r.present) return k + 1;
  }
  return std::nullopt;
}

}  // namespace facet::sim
