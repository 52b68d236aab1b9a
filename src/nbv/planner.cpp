// The view planner: candidates the arm reaches, the per-face and per-cell memory of what the views
// measured, and the score of every candidate from its rendered views (planner.hpp has the formula).
#include "facet/nbv/planner.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <unordered_map>

#include "facet/brep/geometry.hpp"
#include "facet/core/error.hpp"

namespace facet::nbv {
namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// A predicted face is drawn only where it is in front of the world or within this behind it: the
// world's own face there would hide it otherwise, and a missing wall sits on the placed model.
constexpr double kPredictedDepthTol_m = 0.01;
// A face counts as measured from a view with at least this many measurable pixels at the planner's
// resolution (the sensor's min_face_pixels scaled, but never below 2: one pixel is an accident).
constexpr int kMinPixelsFloor = 2;
// The model's bottom: its face whose outward normal points down, within this of -z.
constexpr double kBottomNormalZ = -0.9;

// The working surface's face of a B-Rep (the table), or null.
const brep::Face* workingSurface(const brep::BRep& b) {
  for (const auto& f : b.faces()) {
    if (f.working_surface) return &f;
  }
  return nullptr;
}

Eigen::AlignedBox3d boxOf(const brep::FaceInput& f) {
  Eigen::AlignedBox3d box;
  for (const auto& p : f.outer) box.extend(p);
  return box;
}

// The score looks at every kTableStride-th pixel of the table in each direction: a cell is ~9 pixels
// wide at the planner's resolution, so a cell a view sees is still counted.
constexpr int kTableStride = 2;

// Where a pixel's ray meets depth z, in the world: eye + z · (a + i b + j c), the camera's rays
// written once per view.
struct Rays {
  Eigen::Vector3d eye, a, b, c;
  Rays(const Eigen::Isometry3d& T, const sensor::PinholeCamera& K)
      : eye(T.translation()),
        a(T.linear() * Eigen::Vector3d(-K.cx / K.fx, -K.cy / K.fy, 1.0)),
        b(T.linear() * Eigen::Vector3d(1.0 / K.fx, 0.0, 0.0)),
        c(T.linear() * Eigen::Vector3d(0.0, 1.0 / K.fy, 0.0)) {}
  Eigen::Vector3d at(int i, int j, double z) const { return eye + z * (a + i * b + j * c); }
};

void checkCandidateParams(const CandidateParams& p) {
  auto need = [](bool ok, const char* what) {
    if (!ok) throw Error(fmt::format("candidate parameters: {}", what));
  };
  need(p.count > 0, "count must be positive");
  need(p.height_min_m > 0 && p.height_max_m >= p.height_min_m, "height band must be positive and ordered");
  need(p.tilt_min_deg >= 0 && p.tilt_max_deg >= p.tilt_min_deg && p.tilt_max_deg < 90,
       "tilt band must lie in [0, 90) degrees, ordered");
  need(p.target_grid >= 1, "target_grid must be at least 1");
  need(p.target_margin_m >= 0, "target_margin_m must not be negative");
}

// Eyes around every target, on azimuth × tilt rings at distances inside the sensor's range, in a
// seeded order so that `count` reachable ones spread over the targets.
std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> eyeTargetPairs(const brep::BRep& table,
                                                                        const sensor::SensorLimits& limits,
                                                                        const CandidateParams& p) {
  const brep::Face* ws = workingSurface(table);
  if (ws == nullptr) throw Error("reachableCandidates: the B-Rep has no working surface face");
  const auto inputs = table.faceInputs();
  Eigen::AlignedBox3d box;
  for (const auto& f : inputs) {
    if (f.working_surface) box = boxOf(f);
  }
  const double top = box.max().z();
  const Eigen::Vector3d lo = box.min() + Eigen::Vector3d(p.target_margin_m, p.target_margin_m, 0);
  const Eigen::Vector3d hi = box.max() - Eigen::Vector3d(p.target_margin_m, p.target_margin_m, 0);
  const double d_min = limits.range_min_m + 0.15, d_max = limits.range_max_m - 0.25;
  if (d_max <= d_min) throw Error("reachableCandidates: the sensor's range leaves no viewing distance");
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> out;
  const int n = p.target_grid;
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      const double fx = n == 1 ? 0.5 : static_cast<double>(a) / (n - 1),
                   fy = n == 1 ? 0.5 : static_cast<double>(b) / (n - 1);
      const Eigen::Vector3d target(lo.x() + fx * (hi.x() - lo.x()), lo.y() + fy * (hi.y() - lo.y()), top);
      for (int az = 0; az < 12; ++az) {
        const double phi = 2.0 * std::numbers::pi * az / 12.0;
        for (int t = 0; t < 3; ++t) {
          const double tilt = (p.tilt_min_deg + (p.tilt_max_deg - p.tilt_min_deg) * t / 2.0) * std::numbers::pi / 180.0;
          for (double d : {d_min + 0.25 * (d_max - d_min), d_min + 0.6 * (d_max - d_min)}) {
            const Eigen::Vector3d dir(std::sin(tilt) * std::cos(phi), std::sin(tilt) * std::sin(phi), std::cos(tilt));
            const Eigen::Vector3d eye = target + d * dir;
            const double height = eye.z() - top;
            if (height >= p.height_min_m && height <= p.height_max_m) out.emplace_back(eye, target);
          }
        }
      }
    }
  }
  std::mt19937_64 rng(p.seed);
  std::shuffle(out.begin(), out.end(), rng);
  return out;
}

}  // namespace

std::vector<Candidate> reachableCandidates(const robot::RobotSetup& robot, const brep::BRep& working_surface,
                                           const sensor::SensorLimits& limits, const CandidateParams& params) {
  checkCandidateParams(params);
  std::vector<Candidate> out;
  for (const auto& [eye, target] : eyeTargetPairs(working_surface, limits, params)) {
    if (static_cast<int>(out.size()) == params.count) break;
    try {
      const robot::ReachedView r = robot::reachView(robot, eye, target, "candidate");
      out.push_back(Candidate{fmt::format("c{:02}", out.size()), r.T_world_cam, r.q_rad, target});
    } catch (const Error&) {
      // Not reachable within the joint limits: not a candidate.
    }
  }
  if (out.empty()) throw Error("reachableCandidates: the arm reaches none of the candidate views");
  return out;
}

Planner::Planner(PlannerParams params, std::vector<Candidate> candidates, const robot::RobotSetup& robot,
                 const sensor::SensorConfig& sensor, gpu::Projector& projector)
    : params_(std::move(params)), candidates_(std::move(candidates)), projector_(projector) {
  if (!(params_.scale > 0.0 && params_.scale <= 1.0)) {
    throw Error(fmt::format("planner: scale {} must lie in (0, 1]", params_.scale));
  }
  if (candidates_.empty()) throw Error("planner: no candidate views");
  for (const auto& c : candidates_) {
    const robot::ReachedView r = robot::viewFromJoints(robot, c.q_rad);  // throws on a joint outside its limits
    const Eigen::Isometry3d d = r.T_world_cam.inverse() * c.T_world_cam;
    if (d.translation().norm() > 1e-3 || Eigen::AngleAxisd(d.linear()).angle() > 0.2 * std::numbers::pi / 180.0) {
      throw Error(fmt::format("planner: candidate {}: its joint angles do not give its pose", c.label));
    }
    poses_.push_back(c.T_world_cam);
  }
  camera_ = sensor.camera.scaled(params_.scale);
  limits_ = sensor.limits;
  limits_.min_face_pixels = std::max(
      kMinPixelsFloor, static_cast<int>(std::lround(sensor.limits.min_face_pixels * params_.scale * params_.scale)));
}

void Planner::observe(const brep::BRep& world_before, const brep::BRep& world_after,
                      const Eigen::Isometry3d& T_world_cam) {
  // Where the scene changed: the boxes of the faces the update deleted and of those it added.
  std::vector<Eigen::AlignedBox3d> changed;
  const auto before = world_before.faceInputs(), after = world_after.faceInputs();
  for (const auto& f : before) {
    if (!f.working_surface && f.id && world_after.findFace(*f.id) == brep::kInvalid) changed.push_back(boxOf(f));
  }
  for (const auto& f : after) {
    if (!f.working_surface && f.id && world_before.findFace(*f.id) == brep::kInvalid) changed.push_back(boxOf(f));
  }
  for (const auto& f : after) {
    if (f.working_surface || !f.id) continue;
    Eigen::AlignedBox3d near = boxOf(f);
    near.extend(near.min() - Eigen::Vector3d::Constant(kNearChange_m))
        .extend(near.max() + Eigen::Vector3d::Constant(kNearChange_m));
    if (std::any_of(changed.begin(), changed.end(), [&](const Eigen::AlignedBox3d& b) { return near.intersects(b); })) {
      seen_.erase(*f.id);
    }
  }
  observe(world_after, T_world_cam);
}

void Planner::observe(const brep::BRep& world_after, const Eigen::Isometry3d& T_world_cam) {
  const scene::Projection p = projector_.project(world_after, camera_, T_world_cam, limits_);
  ++views_;
  std::vector<std::uint32_t> from;  // the candidates this view was taken from (one, or none)
  for (std::size_t c = 0; c < poses_.size(); ++c) {
    const Eigen::Isometry3d& T = poses_[c];
    const double axis = std::acos(std::clamp(T.linear().col(2).dot(T_world_cam.linear().col(2)), -1.0, 1.0));
    if ((T.translation() - T_world_cam.translation()).norm() < kSameViewEye_m && axis < kSameViewAxis_rad) {
      from.push_back(static_cast<std::uint32_t>(c));
    }
  }
  for (std::size_t f = 0; f < world_after.faces().size(); ++f) {
    if (p.face_pixels[f] < static_cast<std::uint32_t>(limits_.min_face_pixels)) continue;
    Seen& s = seen_[world_after.faces()[f].id];
    ++s.times;
    s.last_view = views_;
    for (std::uint32_t c : from) {
      if (std::find(s.from.begin(), s.from.end(), c) == s.from.end()) s.from.push_back(c);
    }
  }
  const brep::Face* ws = workingSurface(world_after);
  if (ws == nullptr) return;
  ensureGrid(world_after);
  const Rays rays(T_world_cam, camera_.left);
  for (int j = 0; j < p.height; ++j) {
    for (int i = 0; i < p.width; ++i) {
      const std::size_t k = p.index(i, j);
      if (p.face_id[k] != ws->id || !p.measurable(k)) continue;
      const long cell = grid_.cell(rays.at(i, j, p.depth_m[k]));
      if (cell >= 0) grid_.seen[static_cast<std::size_t>(cell)] = 1;
    }
  }
}

void Planner::ensureGrid(const brep::BRep& world) {
  if (!grid_.seen.empty()) return;
  for (const auto& f : world.faceInputs()) {
    if (!f.working_surface) continue;
    const Eigen::AlignedBox3d box = boxOf(f);
    grid_.origin = box.min().head<2>();
    grid_.nx = static_cast<int>(std::ceil((box.max().x() - box.min().x()) / kTableCell_m));
    grid_.ny = static_cast<int>(std::ceil((box.max().y() - box.min().y()) / kTableCell_m));
    grid_.seen.assign(static_cast<std::size_t>(std::max(grid_.nx, 1)) * static_cast<std::size_t>(std::max(grid_.ny, 1)),
                      0);
    return;
  }
}

long Planner::TableGrid::cell(const Eigen::Vector3d& p) const {
  const int i = static_cast<int>(std::floor((p.x() - origin.x()) / kTableCell_m));
  const int j = static_cast<int>(std::floor((p.y() - origin.y()) / kTableCell_m));
  if (i < 0 || j < 0 || i >= nx || j >= ny) return -1;
  return static_cast<long>(j) * nx + i;
}

int Planner::timesSeen(brep::FaceId face) const {
  const auto it = seen_.find(face);
  return it == seen_.end() ? 0 : it->second.times;
}

namespace {

// A facet of a tessellated curved surface (a can's side): a neighbour meets it at less than
// kFacetAngle_rad. A reconstruction never gives it as one face (its patches run over several), so
// no view would ever make it present.
constexpr double kFacetAngle_rad = 12.0 * std::numbers::pi / 180.0;
bool facetOfCurve(const brep::BRep& b, const brep::Face& f) {
  for (const brep::FaceId g : b.neighbors(f.id)) {
    if (b.face(g).plane.normal.dot(f.plane.normal) > std::cos(kFacetAngle_rad)) return true;
  }
  return false;
}

}  // namespace

bool Planner::reconstructable(const brep::BRep& b, std::size_t face) const {
  const brep::FacePolygon fp = brep::facePolygon(b, static_cast<brep::Index>(face));
  double kept = 0.0;
  for (const auto& part : brep::grow(fp.polygon, -params_.face_inset_m)) kept += brep::area(part);
  return kept >= params_.min_face_area_m2;
}

brep::BRep Planner::predictedFaces(const PlanInputs& in) const {
  std::vector<brep::FaceInput> faces;
  for (const auto& r : in.recognitions) {
    const brep::ObjectModel* model = in.database.find(r.hypothesis.model);
    if (model == nullptr) continue;
    const brep::BRep placed = model->brep.transformed(r.hypothesis.T_world_model);
    const auto inputs = placed.faceInputs();
    for (std::size_t m = 0; m < placed.faces().size(); ++m) {
      const brep::Face& f = placed.faces()[m];
      if (f.plane.normal.z() < kBottomNormalZ) continue;  // on the table: no view sees it
      if (model->curved && facetOfCurve(placed, f)) continue;
      if (!reconstructable(placed, m)) continue;
      const bool present = std::any_of(in.world.faces().begin(), in.world.faces().end(), [&](const brep::Face& g) {
        return scene::correspond(g, in.world, f, placed, params_.eta);
      });
      if (present) continue;
      brep::FaceInput input = inputs[m];
      input.id.reset();
      input.working_surface = false;
      faces.push_back(std::move(input));
    }
  }
  if (faces.empty()) return {};
  std::vector<std::pair<brep::FaceId, std::string>> dropped;  // faces of two hypotheses that cross: one is enough
  return brep::BRep::buildDroppingConflicts(faces, {}, dropped);
}

Plan Planner::plan(const PlanInputs& in) {
  const auto t = Clock::now();
  const brep::BRep predicted = predictedFaces(in);
  ensureGrid(in.world);
  projector_.projectMany(in.world, camera_, poses_, limits_, world_views_);
  if (!predicted.faces().empty()) projector_.projectMany(predicted, camera_, poses_, limits_, predicted_views_);
  const double render_ms = msSince(t);
  Plan plan = score(in, predicted, world_views_, predicted_views_);
  plan.render_ms = render_ms;
  return plan;
}

namespace {

// d_c(f) of planner.hpp, from a face's measurable pixels.
double decided(std::uint32_t pixels, double decide_pixels) {
  return std::min(1.0, static_cast<double>(pixels) / decide_pixels);
}

}  // namespace

Plan Planner::score(const PlanInputs& in, const brep::BRep& predicted,
                    const std::vector<scene::Projection>& world_views,
                    const std::vector<scene::Projection>& predicted_views) const {
  const auto t = Clock::now();
  if (world_views.size() != candidates_.size() ||
      (predicted_views.size() != candidates_.size() && !predicted.faces().empty())) {
    throw Error(fmt::format("planner: {} world and {} predicted views for {} candidates", world_views.size(),
                            predicted_views.size(), candidates_.size()));
  }
  Plan plan;
  plan.predicted_faces = predicted.faces().size();
  const FaceWeights fw = faceWeights(in, plan);
  const std::vector<Eigen::AlignedBox3d> obstacles = obstaclesOf(in.world);
  plan.unseen_table_share = unseenTableShare();
  std::vector<std::uint32_t> counted(grid_.seen.size(), 0);  // the last candidate (+1) that counted a cell
  plan.scores.resize(candidates_.size());
  for (std::size_t c = 0; c < candidates_.size(); ++c) {
    ScoreTerms& s = plan.scores[c];
    const Eigen::Vector3d eye = candidates_[c].T_world_cam.translation();
    s.excluded = std::any_of(obstacles.begin(), obstacles.end(), [&](const Eigen::AlignedBox3d& b) {
      return b.exteriorDistance(eye) < params_.clearance_m;
    });
    scoreView(c, fw, predicted, world_views[c], predicted.faces().empty() ? nullptr : &predicted_views[c], counted, s);
    if (in.q_now.size() == candidates_[c].q_rad.size()) {
      const double dq = (candidates_[c].q_rad - in.q_now).norm();
      s.travel = params_.weights.travel_per_rad * dq;
      s.current = dq < kSamePose_rad;
    }
    s.total = s.waiting + s.unrecognised + s.predicted + s.unseen_table + s.stale - s.travel;
    if (!s.excluded && !s.current && (!plan.best || s.total > plan.scores[*plan.best].total)) plan.best = c;
  }
  describe(plan);
  plan.score_ms = msSince(t);
  return plan;
}

Planner::FaceWeights Planner::faceWeights(const PlanInputs& in, Plan& plan) const {
  const ScoreWeights& w = params_.weights;
  std::vector<brep::FaceId> explained;
  for (const auto& r : in.recognitions) {
    if (r.views >= params_.confident_views)
      explained.insert(explained.end(), r.explained_faces.begin(), r.explained_faces.end());
  }
  std::sort(explained.begin(), explained.end());
  FaceWeights fw;
  fw.waiting.assign(in.world.faces().size(), 0.0);
  fw.unrecognised.assign(in.world.faces().size(), 0.0);
  fw.stale.assign(in.world.faces().size(), 0.0);
  fw.measured_from.assign(in.world.faces().size(), nullptr);
  for (std::size_t f = 0; f < in.world.faces().size(); ++f) {
    const brep::Face& face = in.world.faces()[f];
    if (face.working_surface) {
      fw.table = face.id;
      continue;
    }
    const auto it = seen_.find(face.id);
    if (it != seen_.end() && !it->second.from.empty()) fw.measured_from[f] = &it->second.from;
    if (it == seen_.end() || it->second.times < 2) {
      fw.waiting[f] = w.waiting;
      ++plan.waiting_faces;
    } else if (views_ - it->second.last_view >= params_.stale_after_views) {
      fw.stale[f] = w.stale;
      ++plan.stale_faces;
    }
    if (!std::binary_search(explained.begin(), explained.end(), face.id)) {
      fw.unrecognised[f] = w.unrecognised;
      ++plan.unrecognised_faces;
    }
  }
  return fw;
}

std::vector<Eigen::AlignedBox3d> Planner::obstaclesOf(const brep::BRep& world) {
  std::vector<Eigen::AlignedBox3d> out;
  for (const auto& f : world.faceInputs()) {
    if (!f.working_surface) out.push_back(boxOf(f));
  }
  return out;
}

double Planner::unseenTableShare() const {
  if (grid_.seen.empty()) return 1.0;
  const auto seen = std::count(grid_.seen.begin(), grid_.seen.end(), std::uint8_t{1});
  return 1.0 - static_cast<double>(seen) / static_cast<double>(grid_.seen.size());
}

// One candidate's terms: world faces from their pixel counts; the predicted faces and the table's
// cells from a pass over the pixels. `counted` (one entry per table cell) spares a set per view.
void Planner::scoreView(std::size_t c, const FaceWeights& fw, const brep::BRep& predicted, const scene::Projection& pw,
                        const scene::Projection* pp, std::vector<std::uint32_t>& counted, ScoreTerms& s) const {
  const auto& K = camera_.left;
  const bool sizes = pw.width == K.width && pw.height == K.height && pw.face_pixels.size() == fw.waiting.size() &&
                     (pp == nullptr || (pp->width == K.width && pp->height == K.height &&
                                        pp->face_pixels.size() == predicted.faces().size()));
  if (!sizes) {
    throw Error(
        fmt::format("planner: candidate {}: its views are not {} x {} projections of the world and the "
                    "predicted faces",
                    c, K.width, K.height));
  }
  const double decide = static_cast<double>(kDecidePixels * limits_.min_face_pixels);
  for (std::size_t f = 0; f < fw.waiting.size(); ++f) {
    if (pw.face_pixels[f] == 0) continue;
    const double d = decided(pw.face_pixels[f], decide);
    s.stale += fw.stale[f] * d;
    // From a pose that measured f already, the view would measure it again as it did: that decides
    // nothing the first measurement did not (a face waits for a second view, not a second frame).
    const auto* from = fw.measured_from[f];
    if (from != nullptr && std::find(from->begin(), from->end(), static_cast<std::uint32_t>(c)) != from->end())
      continue;
    s.waiting += fw.waiting[f] * d;
    s.unrecognised += fw.unrecognised[f] * d;
  }
  if (pp != nullptr) {  // predicted faces count where the world does not hide them
    std::vector<std::uint32_t> in_front(predicted.faces().size(), 0);
    for (std::size_t k = 0; k < pp->face_id.size(); ++k) {
      if (pp->measurable(k) && pp->depth_m[k] < pw.depth_m[k] + kPredictedDepthTol_m) {
        ++in_front[static_cast<std::size_t>(predicted.findFace(pp->face_id[k]))];
      }
    }
    for (std::uint32_t n : in_front) s.predicted += params_.weights.predicted * decided(n, decide);
  }
  if (grid_.seen.empty() || fw.table == brep::kNoFace) return;
  const Rays rays(poses_[c], K);
  const auto stamp = static_cast<std::uint32_t>(c + 1);
  std::size_t cells = 0;
  for (int j = 0; j < pw.height; j += kTableStride) {
    for (int i = 0; i < pw.width; i += kTableStride) {
      const std::size_t k = pw.index(i, j);
      if (pw.face_id[k] != fw.table || !pw.measurable(k)) continue;
      const long cell = grid_.cell(rays.at(i, j, pw.depth_m[k]));
      if (cell < 0 || grid_.seen[static_cast<std::size_t>(cell)] || counted[static_cast<std::size_t>(cell)] == stamp)
        continue;
      counted[static_cast<std::size_t>(cell)] = stamp;
      ++cells;
    }
  }
  s.unseen_table = params_.weights.unseen_table * static_cast<double>(cells);
}

void Planner::describe(Plan& plan) const {
  if (!plan.best) {
    plan.stop = true;
    plan.reason = "every candidate is excluded (too close to an object, or the view the arm is at)";
    return;
  }
  const ScoreTerms& b = plan.scores[*plan.best];
  double deciding = -std::numeric_limits<double>::infinity();  // the best score less its stale term
  for (const auto& s : plan.scores) {
    if (!s.excluded && !s.current) deciding = std::max(deciding, s.total - s.stale);
  }
  plan.stop = deciding < params_.stop_score;
  const std::string left = fmt::format(
      "{} faces waiting, {} unrecognised, {} predicted faces missing, {:.0f} % of the table unseen, {} stale",
      plan.waiting_faces, plan.unrecognised_faces, plan.predicted_faces, 100.0 * plan.unseen_table_share,
      plan.stale_faces);
  if (plan.stop) {
    plan.reason = fmt::format("no reachable view decides {:.2f} faces (best {:.2f} without stale faces); left: {}",
                              params_.stop_score, deciding, left);
    return;
  }
  // The largest term names what the view is for.
  const std::pair<double, const char*> terms[] = {{b.waiting, "faces waiting for a decision"},
                                                  {b.unrecognised, "unrecognised faces"},
                                                  {b.predicted, "missing faces of a hypothesis"},
                                                  {b.unseen_table, "unseen table"},
                                                  {b.stale, "faces not looked at lately"}};
  const auto* top = std::max_element(std::begin(terms), std::end(terms),
                                     [](const auto& a, const auto& c) { return a.first < c.first; });
  plan.reason =
      fmt::format("{} for {} (score {:.2f}); left: {}", candidates_[*plan.best].label, top->second, b.total, left);
}

}  // namespace facet::nbv
