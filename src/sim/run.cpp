// The scenario runner: one run of a scenario through the real pipeline (simulated N10 → reconstruct
// → SceneTracker), view by view, with the ground truth's bookkeeping (truth.cpp) and the pictures;
// Runner's run and runStatic, and the runner's state that explore.cpp shares (RunnerImplBase).
#include "facet/sim/run.hpp"

#include <facet/sim/recog_scene.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/image_io.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/tracker/tracker.hpp"
#include "sim/run_internal.hpp"
#include "sim/truth.hpp"

namespace facet::sim {

std::uint64_t detail::mix(std::uint64_t a, std::uint64_t b) {
  std::uint64_t x = a * 0x9E3779B97F4A7C15ull ^ (b + 0x632BE59BD9B4E019ull + (a << 6) + (a >> 2));
  x ^= x >> 31;
  return x * 0xBF58476D1CE4E5B9ull;
}

RobotSetup detail::robotFor(const RunParams& params, const Scenario& scenario) {
  RobotSetup robot = params.robot;
  if (scenario.T_world_base) robot.T_world_base = *scenario.T_world_base;
  return robot;
}

double detail::msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

namespace {

using detail::attributedOnly;
using detail::carryOrigins;
using detail::Clock;
using detail::crossOwnerMerges;
using detail::judgeDeletions;
using detail::mix;
using detail::ModelFrames;
using detail::msSince;
using detail::Origins;
using detail::presentIn;
using detail::reportName;
using detail::scoreRecognition;
using detail::tallyOwners;

void writeFacesPng(const scene::Projection& p, const std::filesystem::path& path) {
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
    for (int ch = 0; ch < 3; ++ch)
      rgb[3 * k + static_cast<std::size_t>(ch)] =
          static_cast<std::uint8_t>(shade * static_cast<float>(c[static_cast<std::size_t>(ch)]));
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
  std::map<brep::FaceId, PixelVote> votes;          // owner of each current face (pixels)
  std::map<brep::FaceId, FaceOwner> before, after;  // attributed world faces around the update
};

// One run of a scenario through the pipeline: the simulated scene, the tracker, the recogniser and
// the ground truth's bookkeeping, carried from view to view.
class ScenarioRun {
 public:
  ScenarioRun(const Scenario& scenario, const RunParams& params, const brep::ObjectDatabase& database,
              SimulatedN10& sensor, ModelFrames& frames, const PoseErrorModel& pose_model, bool static_run)
      : scenario_(scenario),
        params_(params),
        database_(database),
        sensor_(sensor),
        frames_(frames),
        pose_model_(pose_model),
        static_run_(static_run),
        kind_(scenario.recognizer.value_or(params.recognizer)),
        robot_(detail::robotFor(params, scenario)),
        tracker_config_(trackerConfig(params, scenario, kind_)),
        tracker_(tracker_config_, database),
        recognizer_(params.oracle),
        table_(tableConfig(scenario.table)) {
    startScene();
    result_.name = static_run_ ? scenario_.name + "_static" : scenario_.name;
    result_.recognizer = kind_;
    result_.pose_error.level = poseErrorLevelName(pose_model_.params().level);
    if (const auto& he = pose_model_.handEye()) {
      result_.pose_error.runs = 1;
      result_.pose_error.hand_eye_translation_sum_mm =
          calib::translationErrorMm(he->T_flange_cam, pose_model_.trueFlangeCam());
      result_.pose_error.hand_eye_rotation_sum_deg =
          calib::rotationErrorDeg(he->T_flange_cam, pose_model_.trueFlangeCam());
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
    const PoseErrorModel::Poses poses =
        pose_model_.poses(robot_.T_world_base, v.reached.q_rad, mix(scenario_seed_, kPoseSeedStream + k));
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
      hypotheses_ = recognizer_.recognize(tracker_.world(), result_.history, params_.change.eta,
                                          mix(scenario_seed_, kRecognizerSeedStream + k));
      v.result.timings.recognize_ms = msSince(t);
    } else {
      hypotheses_ = recog::hypothesesOf(v.report.recognitions);
      v.result.timings.recognize_ms = v.report.timings.recognize_ms;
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
        throw e.withContext(v.ctx);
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
      throw e.withContext(v.ctx + ": reconstruction");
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
      const std::vector<scene::Hypothesis> given =
          kind_ == RecognizerKind::kOracle ? hypotheses_ : std::vector<scene::Hypothesis>{};
      // With the cloud, so that the classifier reads the measured depth as the world faces' evidence.
      v.report = tracker_.integrate(v.rr.brep, v.cap.cloud, v.T_reported, given);
    } catch (const Error& e) {
      throw e.withContext(v.ctx);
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
    judgeDeletions(v.report.update, v.world_before, origins_, v.report.changes.added, v.votes, state_, vr.view,
                   result_.history, vr);
    vr.cross_owner_merges = crossOwnerMerges(v.report, origins_, v.votes);
    carryOrigins(origins_, v.world_before, world_after, tracker_.lastCurrent(), v.report, v.votes);
    v.after = attributedOnly(origins_);
    auto present = [&](const FaceOwner& o) { return presentIn(o, state_, vr.view); };
    for (auto id : vr.added) {
      const auto it = v.votes.find(id);
      vr.owners_current[id] = it != v.votes.end() && it->second.attributed()
                                  ? reportName(it->second.owner, present(it->second.owner))
                                  : "?";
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
      if (it == v.after.end())
        ++vr.unexplained_faces;
      else if (!present(it->second))
        ++vr.ghost_faces;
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
    const Eigen::Isometry3d& T =
        v.report.registration.T_world_cam;  // where facet believes the camera was: after registration
    const brep::BRep& world_after = tracker_.world();
    const scene::Projection pw = sensor_.render(v.world_before, T, limits);
    const scene::Projection pc = sensor_.render(tracker_.lastCurrent(), T, limits);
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
  std::vector<scene::Hypothesis> hypotheses_;  // the recogniser's (either kind), from the last view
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
  const PoseErrorModel& pose_model =
      poseModel(scenario.pose_error.value_or(params.pose_error), robotFor(params, scenario));
  return ScenarioRun(scenario, params, database, sensor, frames, pose_model, static_run).run(source);
}

const PoseErrorModel& detail::RunnerImplBase::poseModel(const PoseErrorParams& p, const RobotSetup& robot) {
  // Everything that changes the model is in the key; the base pose is not (it is known exactly).
  std::string key = fmt::format("{}|{}|{}|{}|{}|{}|{}|{}|{}|", params.seed, static_cast<int>(p.level), p.scale,
                                p.joint_sigma_deg, p.dh_length_sigma_m, p.dh_angle_sigma_deg, p.calibrate_hand_eye,
                                p.hand_eye_views, p.hand_eye_dot_sigma_px);
  for (const auto& j : robot.robot.joints)
    key += fmt::format("{},{},{},{},{},{};", j.a_m, j.d_m, j.alpha_rad, j.theta_offset_rad, j.q_min_rad, j.q_max_rad);
  for (Eigen::Index k = 0; k < 16; ++k) key += fmt::format("{},", robot.T_flange_cam.matrix()(k));
  if (const auto it = pose_models.find(key); it != pose_models.end()) return it->second;
  return pose_models
      .emplace(key, PoseErrorModel(robot.robot, robot.T_flange_cam, p, mix(params.seed, kPoseModelSeedStream)))
      .first->second;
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

}  // namespace facet::sim
