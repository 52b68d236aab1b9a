#pragma once
/// @file
/// Running scenarios through the real pipeline, view by view:
///   changes → simulated N10 cloud → recon::reconstruct (world frame) → SceneTracker::integrate
///   (projectPair → classify → updateWorld → the recogniser stage, whose hypotheses the next view
///   deletes by; or, with RecognizerKind::kOracle, the simulated recogniser's from the ground truth),
/// the recognition scored against the truth, and the paper's evaluation (section 4.1): dynamic run vs a static run of the final scene.
/// Runner::explore closes the loop with the view planner (nbv::Planner) choosing the views after
/// the first; evaluateExplore compares it, and a random baseline, with the fixed views.

#include <facet/change/change.hpp>
#include <facet/nbv/planner.hpp>
#include <facet/recog/recognizer.hpp>
#include <facet/recon/reconstruct.hpp>
#include <facet/sim/pose_error.hpp>
#include <facet/sim/recognizer.hpp>
#include <facet/sim/scenario.hpp>
#include <facet/sim/sensor.hpp>
#include <facet/sim/views.hpp>
#include <facet/update/update.hpp>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace facet::sim {

struct RunParams {
  SimSensorConfig sensor = nominalSimSensor();
  recon::ReconstructParams recon;
  change::ChangeParams change;
  update::UpdateParams update;
  /// Whose hypotheses the tracker deletes by (a scenario's "recognizer" overrides it): kFacet turns
  /// the tracker's recogniser stage on (TrackerConfig::recognize); kOracle hands it the simulated
  /// recogniser's, which reads the ground truth.
  RecognizerKind recognizer = RecognizerKind::kFacet;
  recog::RecognizerParams recog;  ///< the tracker's recogniser (kFacet)
  OracleParams oracle;            ///< the simulated recogniser (kOracle)
  RobotSetup robot;
  /// Where facet is told the camera is (pose_error.hpp): `none` hands it the true pose; `robot` the
  /// reported one (perturbed DH table, encoder noise, a calibrated X). The sensor always captures at
  /// the true pose. A scenario's "pose_error" overrides it.
  PoseErrorParams pose_error;
  /// View-to-world registration in the tracker (TrackerConfig::registration.enabled, once the
  /// tracker has it): on by default; off to see what the pose error does unaided.
  bool registration = true;
  std::uint64_t seed = 1;  ///< sensor noise, recogniser draws and the robot's errors (pose_error)
  /// The projector of the simulated sensor and of the tracker (one choice for both).
  gpu::ProjectorOptions projector;
  /// Folder for pictures per view (world before / after, classification overlay, cloud); none when empty.
  std::filesystem::path png_dir;
};

/// Stage times of one view, milliseconds.
struct ViewTimings {
  double capture_ms = 0;  ///< simulated sensor (not part of the pipeline)
  double reconstruct_ms = 0;
  double project_ms = 0;
  double classify_ms = 0;
  double update_ms = 0;
  /// The recogniser: the tracker's stage (kFacet, part of the pipeline) or the simulated one (kOracle,
  /// not part of it).
  double recognize_ms = 0;
  double pipeline_ms = 0;  ///< reconstruct + the tracker's total (project, classify, update; recognise with kFacet)
};

/// How the hypotheses after a view compare with the truth (never fed back into the pipeline). A
/// hypothesis is right when a placement present in the view has its model and lies within 5 mm and 3°
/// of it (recog::poseError, modulo the model's symmetries; truth.cpp, kRightTranslationMax_m and
/// kRightRotationMax_rad); each placement makes one hypothesis right, the next ones for it count as
/// wrong. A placement is recognisable when the world after the view η-matches at least 30 % of its
/// non-bottom area (matchObject; kRecognisableAreaMin). Sums, so views and runs add up.
struct RecognitionScore {
  std::size_t hypotheses = 0;    ///< hypotheses after the view
  std::size_t right = 0;         ///< of those: right
  std::size_t present = 0;       ///< placements present in the view
  std::size_t recognisable = 0;  ///< of those: recognisable
  std::size_t found = 0;         ///< recognisable placements with a right hypothesis
  std::size_t found_early = 0;   ///< placements not yet recognisable with a right hypothesis (not in recall)
  /// Of the recognisable placements and those found: the curved models' (can, mug, bowl), which facet's
  /// recogniser does not index (recog::Recognizer): the recall it can reach is over the others.
  std::size_t recognisable_curved = 0;
  std::size_t found_curved = 0;
  /// Of the placements present and of those with a right hypothesis (recognisable or not): the curved
  /// models' (for viewsUntilRecognised without them).
  std::size_t present_curved = 0;
  std::size_t claimed_curved = 0;
  double translation_error_sum_m = 0;  ///< over the right hypotheses
  double rotation_error_sum_rad = 0;
  double precision() const;               ///< right / hypotheses (1 without hypotheses)
  double recall() const;                  ///< found / recognisable (1 without a recognisable placement)
  double recallPolyhedral() const;        ///< the same without the curved models' placements
  double meanTranslationError_m() const;  ///< over the right ones (0 without)
  double meanRotationError_rad() const;
  RecognitionScore& operator+=(const RecognitionScore& o);
};

/// Ground truth: who a face belongs to comes from the simulation's own bookkeeping, never
/// from η or the classifier's parameters. A current face takes the owner of most of its labelled
/// pixels in the sensor's truth image; it belongs to that owner when the share is at least 70 %
/// (truth.hpp, kOwnerPixelShareMin), and to nobody ("mixed") below. A world face keeps the owner of
/// the current face it was inserted from (the table's seed face: the table), across merges.
struct PixelVote {
  FaceOwner owner;          ///< the owner of most pixels (kArm: `version` is the view the arm was in)
  double share = 0.0;       ///< of the face's labelled pixels, from that owner's scene faces
  std::size_t pixels = 0;   ///< labelled pixels (current face and scene face both known)
  bool attributed() const;  ///< share ≥ 70 %: the face is that owner's
};

/// Votes every current face's owner. @param labels current face per pixel (recon's label image);
/// @param truth_faces scene face per pixel on the same grid (Capture::truth); @param owner_of the
/// scene faces' owners (TruthScene::owner). Faces without a labelled pixel of a known owner get no
/// entry; on grids of different sizes the result is empty.
std::map<brep::FaceId, PixelVote> voteOwners(const std::vector<brep::FaceId>& labels,
                                             const std::vector<brep::FaceId>& truth_faces,
                                             const std::map<brep::FaceId, FaceOwner>& owner_of);

/// One owner's faces in one view, by the bookkeeping: the owner is an object id (every version of
/// it), "arm" (every arm) or "table". A world face is in view when at least 100 of its pixels in φ(W) are measurable
/// (truth.cpp, kInViewPixelsMin): the faces the view can decide on.
struct OwnerTally {
  std::size_t in_view = 0;  ///< world faces (before the update) in view
  std::size_t in_view_removed = 0, in_view_validated = 0, in_view_occluded = 0;  ///< of those: in R, V, O
  std::size_t removed = 0;                                                       ///< world faces in R, in view or not
  std::size_t current = 0;                                                       ///< current faces that are the owner's
  std::size_t added = 0, explained = 0;  ///< of those: in A; explained(g) (W has them already)
  std::size_t after = 0;                 ///< world faces after the update
};

/// A view's expectation against the tallies (missing owners count as empty); one sentence per unmet
/// item, with the counts. A set's expectation needs at least half (truth.cpp, kExpectedShareMin) of
/// the owner's faces in view (A: of its current faces) in that set, not one face:
/// - removed: share in R, no face left after;  occluded: share in O, none in R, faces left;
/// - validated: share in V, none in R, faces left;  added / arm_added: share of its current faces
///   in A (explained ones do not count: W cannot have a surface put down this view), faces after;
/// - arm_gone: no arm face after.
/// `nothing_removed` is about R alone; the Runner checks it.
std::vector<std::string> checkExpectation(const Expectation& expect, const std::map<std::string, OwnerTally>& tally);

/// A deletion from the world model of a surface that is still there: a face of the table,
/// or of an object present at the placement (same version) the face was added from, by the
/// bookkeeping (PixelVote). The owner of most of its pixels decides, even below 70 %: deleting a
/// face that is mostly table deletes table.
struct FalseRemoval {
  brep::FaceId face = brep::kNoFace;  ///< world face ID (before the view's update)
  std::string owner;                  ///< "table", or object id with model and version ("o3 (mug#0)")
  std::string rule;                   ///< why the update deleted it (update::Deletion::rule)
  double area_m2 = 0.0;
  double share = 1.0;  ///< of its pixels from that owner (PixelVote::share)
};

/// How a view of an exploration (Runner::explore) was chosen: the planner's pick (nbv::Planner::plan)
/// or the random baseline's draw, among the same candidates (Runner::candidates).
struct PlannedView {
  std::string candidate;            ///< the candidate's label ("c07")
  std::size_t candidate_index = 0;  ///< in Runner::candidates() order
  bool random = false;              ///< drawn by the random baseline: no plan made, terms and counts empty
  nbv::ScoreTerms terms;            ///< the chosen candidate's score (each term weighted; total = sum - travel)
  /// The plan it came from (reason, counts, times), without its per-candidate scores.
  nbv::Plan plan;
  /// The plan said stop, but scenario changes were still to come: its best view was taken anyway.
  bool stopOverruled() const { return plan.stop; }
  double planMs() const { return plan.render_ms + plan.score_ms; }
};
/// {"candidate", "candidate_index", "random", and for a planned view "score": {every term, "total"},
///  "reason", "stop_overruled", the plan's counts, "plan_ms": {"render", "score", "total"}}: the
///  record of result.json's views and of facet explore's views.json.
nlohmann::json toJson(const PlannedView& planned);

struct ViewResult {
  std::string label;
  std::uint32_t view = 0;
  /// The camera pose facet was given (the robot's report; the true one with pose error `none`).
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
  /// Where the camera was: the sensor captured from here, and the ground truth is judged from here.
  Eigen::Isometry3d T_world_cam_true = Eigen::Isometry3d::Identity();
  /// The pose the tracker integrated the view at: T_world_cam after its registration (equal to it
  /// with registration off).
  Eigen::Isometry3d T_world_cam_integrated = Eigen::Isometry3d::Identity();
  Eigen::VectorXd q_rad;  ///< the joint angles the arm was at (the encoders read them with noise)
  std::size_t cloud_points = 0;
  std::size_t current_faces = 0;
  std::size_t world_faces_before = 0;
  std::size_t world_faces_after = 0;
  std::vector<brep::FaceId> added, validated, removed, occluded;
  std::size_t deleted = 0;
  /// What the update did (its report): the deletions with their rules, merges, insertions (world IDs
  /// of the added faces) and the added faces it left out, with why; for reports.
  update::UpdateReport update;
  std::vector<FalseRemoval> false_removals;  ///< deletions (this view) of faces of unchanged things
  /// Deleted faces (this view, not merged) without an origin record: no false removal can be judged
  /// for them (the bookkeeping lost track; should stay empty).
  std::vector<brep::FaceId> unrecorded_deletions;
  /// World faces merged (this view) with a current face of another owner; the merged face keeps its
  /// own owner in the bookkeeping (a table absorbing a bowl's flat bottom stays "table").
  std::size_t cross_owner_merges = 0;
  std::size_t hypotheses = 0;  ///< hypotheses the update was given (the last view's)
  /// The hypotheses after this view (the next view's), one line each ("3 box_flat: right, 1.2 mm
  /// 0.4 deg (o2)", "4 cube_60: wrong, nearest o1 at 31 mm 12 deg"), and their score.
  std::vector<std::string> recognitions;
  RecognitionScore recognition;
  /// World faces (after) whose owner, by the bookkeeping, is no longer there: an object placement
  /// removed or moved away (an older version), or an arm of an earlier view.
  std::size_t ghost_faces = 0;
  std::size_t unexplained_faces = 0;  ///< world faces (after) with no single owner (mixed, or no record)
  /// Who the faces of the four sets belong to by the bookkeeping ("a", "a#0 (gone)", "arm", "table",
  /// "?" for no single owner), for reports: A's faces are C's, V/R/O's and the deleted faces' are
  /// the world's before the update (the two ID spaces overlap).
  std::map<brep::FaceId, std::string> owners_current, owners_world;
  std::map<std::string, OwnerTally> tally;  ///< per owner ("table", "arm", object id), what checkExpectation judged
  std::vector<std::string> failures;        ///< unmet expectations, one sentence each
  ViewTimings timings;
  std::optional<PlannedView> planned;  ///< explore: how this view was chosen (none for a listed view)
};

struct ScenarioResult {
  std::string name;
  std::vector<ViewResult> views;
  brep::BRep world;  ///< final world model
  /// Where each face of `world` came from, by the bookkeeping (PixelVote): the table, an object
  /// placement (id + version) or the arm (version: its view). Faces without an entry have no single
  /// owner (inserted from a mixed current face).
  std::map<brep::FaceId, FaceOwner> world_origins;
  std::vector<PlacedObject> present;  ///< final ground truth
  std::vector<PlacedObject> history;  ///< every placement ever there
  std::vector<scene::Hypothesis> final_hypotheses;
  RecognizerKind recognizer = RecognizerKind::kFacet;  ///< whose hypotheses the run deleted by
  /// explore: why it ended ("planner: ...", "view budget of 12 reached"); empty for a fixed run.
  std::string stopped;
  /// The pose error applied: reported vs true camera pose over the views, the calibrated X vs the true one.
  PoseErrorSummary pose_error;
  RecognitionScore recognition() const;  ///< summed over the views
  bool passed() const;                   ///< every expectation met
  nlohmann::json toJson() const;
};

/// Explore (Runner::explore): whose views follow the first.
enum class ExploreMode {
  kPlanned,  ///< the view planner's (nbv::Planner)
  kRandom,   ///< the random baseline: candidates drawn without repetition, seeded; no stop rule
};
std::string_view exploreModeName(ExploreMode mode);  ///< "planned", "random"

struct ExploreParams {
  /// Views at most, the first included. It must reach the scenario's last view with changes (those
  /// are always taken, even where the planner would stop earlier): Runner::explore throws otherwise.
  /// kRandom takes exactly this many.
  std::size_t budget = 12;
  ExploreMode mode = ExploreMode::kPlanned;
  nbv::CandidateParams candidates;
  nbv::PlannerParams planner;
  std::uint64_t random_seed = 1;  ///< kRandom: the draws (mixed with RunParams::seed and the scenario name)
  /// Called after every view's update with its result and the world after it (a printout, a check).
  std::function<void(const ViewResult&, const brep::BRep& world_after)> on_view;
};

/// Runs a scenario. Throws facet::Error naming the view on an unreachable pose or a failed step.
/// The Runner keeps the sensor (Vulkan device) between scenarios.
class Runner {
 public:
  explicit Runner(RunParams params, brep::ObjectDatabase database);
  ~Runner();
  Runner(Runner&&) noexcept;
  Runner& operator=(Runner&&) noexcept;

  /// The scenario's views as listed. Throws facet::Error for a planned scenario (ViewMode::kPlanned).
  ScenarioResult run(const Scenario& scenario);
  /// The same views on the final scene of `scenario`, without changes (the paper's static run).
  ScenarioResult runStatic(const Scenario& scenario);
  /// The loop with the view planner in it (the paper's active vision): the first view is
  /// scenario.views[0]; every later one the planner picks among candidates() (ExploreMode::kPlanned)
  /// or the random baseline draws (kRandom), a joint-space view labelled with the candidate's label.
  /// The changes listed for scenario view k are made before the k-th view, whatever its pose. The
  /// planner observes the world after every view. The run stops when the plan says stop, but not
  /// before the last change was made, and at `params.budget`. Expectations are checked for the first
  /// view only; the planned views' are ViewResult::planned. Accepts fixed and planned scenarios.
  /// Throws facet::Error for a budget that does not reach the last change, as run() does otherwise.
  ScenarioResult explore(const Scenario& scenario, const ExploreParams& params = {});
  /// The static reference of an exploration: the final scene of `scenario` explored from scratch,
  /// the first view scenario.views[0], the later ones its own (the paper's static run, planned).
  ScenarioResult exploreStatic(const Scenario& scenario, const ExploreParams& params = {});
  /// The reachable candidate views for the scenario's robot and table under the sensor's limits
  /// (nbv::reachableCandidates), kept per robot, table and parameters: the arm's IK is slow.
  const std::vector<nbv::Candidate>& candidates(const Scenario& scenario, const nbv::CandidateParams& params = {});
  RunParams& params();
  const brep::ObjectDatabase& database() const;
  std::string deviceName() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The paper's comparison of the dynamic and the static reconstruction (η between the two worlds),
/// plus what the truth tells (the bookkeeping: ScenarioResult::world_origins).
struct Comparison {
  std::size_t dynamic_faces = 0, static_faces = 0;
  std::size_t matched_dynamic = 0, matched_static = 0;  ///< faces with an η-match in the other
  std::size_t unmatched_dynamic = 0, unmatched_static = 0;
  std::size_t residual = 0;  ///< unmatched faces (both sides) not explained by a validated hypothesis or the table
  std::size_t residual_dynamic = 0, residual_static = 0;
  /// Dynamic faces whose owner (bookkeeping) is not in the final scene: a removed object, an older
  /// placement of a moved one, or the arm (the static run's scene has none).
  std::size_t ghost_faces = 0;
  std::size_t missing_faces = 0;      ///< faces of present objects the static run has and the dynamic lacks (η)
  std::size_t unexplained_faces = 0;  ///< dynamic faces with no single owner (bookkeeping); not counted as ghosts
  /// Deletion events, over every view of the dynamic run, of faces of the table or of objects present
  /// and unmoved since the face was added (ViewResult::false_removals): the worst error.
  std::size_t false_removals = 0;
  /// Deletions (every view of the dynamic run) of faces without an origin record
  /// (ViewResult::unrecorded_deletions): nobody can judge them, so the evaluation counts them as failures.
  std::size_t unrecorded_deletions = 0;
  /// Faces of present objects (the truth) with an η-match in the dynamic / the static world: counts
  /// that need no reference run, so revisions compare by them even where their static runs differ.
  std::size_t found_dynamic = 0, found_static = 0;
  /// Against another revision's worlds of the same run (EvaluationWorlds::against_dir), where given:
  /// the residual and missing faces of its dynamic world against this static one, of this dynamic
  /// world against its static one, of its two worlds against each other (its own figures, judged
  /// here), and what its worlds found. Zero otherwise.
  std::size_t their_dynamic_residual = 0, their_dynamic_missing = 0;
  std::size_t our_dynamic_residual = 0, our_dynamic_missing = 0;
  std::size_t their_own_residual = 0, their_own_missing = 0;
  std::size_t their_found_dynamic = 0, their_found_static = 0;
  std::vector<std::string> notes;  ///< one line per residual, ghost, missing face or false removal: which and why
  Comparison& operator+=(const Comparison& o);
};
Comparison compare(const ScenarioResult& dynamic_run, const ScenarioResult& static_run,
                   const scene::CorrespondenceParams& eta);

/// Median and 95th percentile of a list (0 for an empty one).
struct Percentiles {
  double median = 0, p95 = 0;
};
Percentiles percentiles(std::vector<double> values);

/// The evaluation protocol over scenes × seeds: for each, the dynamic run, the static run of the final
/// scene from the same views, and their comparison.
struct SceneEvaluation {
  std::string scene;
  std::uint64_t seed = 0;
  Comparison comparison;
  RecognitionScore recognition;  ///< of the dynamic run, over its views
  std::size_t views = 0;         ///< views the dynamic run took
  /// Of the dynamic run: viewsUntilRecognised (none when it never got there), and the same over its
  /// polyhedral objects only (Curved::kLeftOut: what facet's recogniser indexes).
  std::optional<std::size_t> views_until_recognised;
  std::optional<std::size_t> views_until_polyhedral_recognised;
  PoseErrorSummary pose_error;  ///< of the dynamic run
  double seconds = 0;
  std::string error;  ///< a step threw (facet::Error text); the run counts nothing then
};
struct EvaluationResult {
  /// Whose views: "fixed" (evaluate: the scenes' six), "planned" or "random" (evaluateExplore).
  std::string protocol = "fixed";
  std::vector<SceneEvaluation> runs;
  Comparison total;                                    ///< summed over every run that finished
  RecognizerKind recognizer = RecognizerKind::kFacet;  ///< the runner's (scenarios may override it)
  RecognitionScore recognition;                        ///< of the dynamic runs, summed like `total`
  PoseErrorSummary pose_error;                         ///< of the dynamic runs, summed like `total`
  std::size_t errors = 0;                              ///< runs that threw
  std::size_t seeds = 0;
  std::string sensor;  ///< the simulated sensor's name (SimSensorConfig::name)
  /// Per stage, every view of every run (both runs); "plan": render + score of every planned view.
  std::map<std::string, std::vector<double>> stage_ms;
  /// {"scenes": {name: {fields summed over seeds, "per_seed": [...]}}, "total": {...},
  ///  "mean_per_seed": {...}, "timings_ms": {stage: {"median", "p95"}}, "notes": [...],
  ///  "recognizer": "facet" | "oracle", "recognition": {counts, "precision", "recall",
  ///  "mean_translation_error_mm", "mean_rotation_error_deg"}, "pose_error": {"level", "views",
  ///  "mean_translation_mm", "max_translation_mm", "mean_rotation_deg", "max_rotation_deg",
  ///  "hand_eye_translation_mm", "hand_eye_rotation_deg"}}; every scene and seed entry has its
  ///  "recognition" and "pose_error" too.
  nlohmann::json toJson() const;
};
/// What makes an evaluation fail, one line each ("planned: 2 runs failed (...)", "fixed: 1 false
/// removal", "fixed: 3 deletions without an origin record"); empty when it holds. Figures short of the
/// paper's (a residual above its 1) are goals, not failures, and are not listed.
std::vector<std::string> evaluationFailures(const EvaluationResult& result);
/// The evaluation's verdict as `facet demo` prints it: kFail with any evaluationFailures, else kPass
/// where no residual or ghost face is left, else kGoal (no failure, figures short of the paper's).
enum class EvaluationVerdict { kPass, kGoal, kFail };
EvaluationVerdict evaluationVerdict(const EvaluationResult& result);
const char* toString(EvaluationVerdict verdict);  ///< "PASS", "GOAL", "FAIL"

/// One row of the paper's table (section 4.2) and the Comparison figure(s) ours puts beside it: a
/// pair (dynamic / static) where `figure_static` is set, else one count. `key` and `key_static` are
/// the figures' names in the evaluation JSON (comparisonJson). The one list every table prints.
struct PaperRow {
  const char* label;  ///< as the tables print it
  const char* paper;  ///< the paper's figure, "n/a" where it has none
  const char* key;
  std::size_t Comparison::*figure;
  const char* key_static = nullptr;
  std::size_t Comparison::*figure_static = nullptr;
};
std::span<const PaperRow> paperRows();

/// The paper's table (section 4.2) beside ours: mean per seed of the totals over the scenes.
std::string paperTable(const EvaluationResult& result);
/// The same rows for two runs side by side (e.g. the facet recogniser and the oracle), then the
/// recognition of each: precision, recall, mean pose error.
std::string paperTable(const EvaluationResult& result, const EvaluationResult& beside);
/// The paper's rows for several protocols side by side (one column each, headed by its protocol),
/// then per protocol: views used, views until recognised, planning time, recognition.
std::string protocolTable(const std::vector<const EvaluationResult*>& protocols);
/// "precision 0.95 (38/40), recall 0.90 (36/40), pose error 1.8 mm 0.6 deg": one line for reports.
std::string describeRecognition(const RecognitionScore& score);

/// Run parameters from a calib folder: the simulated sensor (sim_n10.json by default) and the robot
/// (kuka_lwr4.json, hand_eye.json) where present, defaults otherwise.
/// @param sim_sensor "n10" (calib_dir/sim_n10.json, the nominal N10 where that file is absent),
///   another name ("consumer": calib_dir/sim_consumer.json, which must exist), or a path to a file
///   (anything ending in .json or holding a '/'). Throws facet::Error naming a missing file.
RunParams loadRunParams(const std::filesystem::path& calib_dir, const std::string& sim_sensor = "n10");
/// The file `sim_sensor` names under loadRunParams' rule (it may not exist).
std::filesystem::path simSensorPath(const std::filesystem::path& calib_dir, const std::string& sim_sensor);
/// $FACET_CALIB_DIR, else a calib/ folder found from the working directory or the executable upwards.
std::filesystem::path defaultCalibDir();
/// The object database from data_dir/objects (index.json), else the built-in one.
brep::ObjectDatabase loadDatabase(const std::filesystem::path& data_dir);
/// The five evaluation scenes from data_dir/scenarios/eval_*.json, else built in (layout seed = index + 1).
std::vector<Scenario> evaluationScenes(const std::filesystem::path& data_dir, const brep::ObjectDatabase& database,
                                       int count = 5);

/// Final worlds of an evaluation, kept or compared: `save_dir` receives each run's
/// <scene>_seed<k>_dynamic.json and _static.json (facet-brep); with `against_dir`, the same files
/// another revision saved there are compared with this revision's (Comparison's their_* and our_*
/// figures). Empty paths: neither. A file missing in `against_dir` throws facet::Error naming it.
struct EvaluationWorlds {
  std::filesystem::path save_dir;
  std::filesystem::path against_dir;
  bool active() const { return !save_dir.empty() || !against_dir.empty(); }
};

EvaluationResult evaluate(
    Runner& runner, const std::vector<Scenario>& scenes, const std::vector<std::uint64_t>& seeds,
    const std::function<void(const SceneEvaluation&, std::size_t done, std::size_t total)>& progress = {},
    const EvaluationWorlds& worlds = {});

/// The same protocol with explored views: per scene and seed, Runner::explore against
/// Runner::exploreStatic (params.mode: planned, or the random baseline). With `match` (an earlier
/// evaluation of the same scenes and seeds, e.g. the planned one), each random run takes as many
/// views as that one's dynamic run of the scene and seed took, its static run the same number.
EvaluationResult evaluateExplore(
    Runner& runner, const std::vector<Scenario>& scenes, const std::vector<std::uint64_t>& seeds,
    const ExploreParams& params,
    const std::function<void(const SceneEvaluation&, std::size_t done, std::size_t total)>& progress = {},
    const EvaluationResult* match = nullptr);

/// Views until every object is recognised: 1 + the first view index k, at or after the scenario's
/// last view with changes (0 without), after whose update every placement present has a right
/// hypothesis (RecognitionScore of view k: found + found_early == present); none when no view of
/// the run gets there. Counted from the start of the run, so fixed and explored runs compare.
/// Curved::kLeftOut asks the same of the polyhedral placements only (the curved models' placements,
/// present_curved and claimed_curved, left out of both sides).
enum class Curved { kCounted, kLeftOut };
std::optional<std::size_t> viewsUntilRecognised(const ScenarioResult& run, const Scenario& scenario,
                                                Curved curved = Curved::kCounted);

}  // namespace facet::sim
