#pragma once
/// @file
/// Next-best-view planning (the paper's active vision, its reference [4]): render the world model
/// from every reachable candidate camera pose at once on the GPU (gpu::Projector::projectMany), count
/// per candidate what that view would decide, and pick the best one. The loop around it (view →
/// B-Rep → update → recognise → plan) is the caller's: sim::Runner::explore and `facet explore`.
///
/// The score of candidate c counts the decisions its view would make, from its projection
/// φ(·, T_c, L') at the planner's resolution (L': the sensor limits, the minimum face size scaled):
///
///   score(c) = w_wait  · Σ_{f waiting}      d_c(f)  +  w_unrec · Σ_{f unrecognised} d_c(f)
///            + w_pred  · Σ_{g predicted}    d_c(g)  +  w_table · |unseen cells c measures|
///            + w_stale · Σ_{f stale}        d_c(f)  −  w_travel · ‖q_c − q_now‖₂
///
///   d_c(f) = min(1, n_c(f) / n_decide),  n_decide = kDecidePixels · L'.min_face_pixels
///
/// - n_c(f): measurable pixels of face f from c (before the minimum-size rule). A face measured with
///   n_decide pixels is decided; more pixels decide nothing more, fewer decide it in part. So the
///   score counts faces, not pixels, and a small missing wall weighs like a large panel.
/// - A view repeats its measurement: for a waiting or unrecognised face f, d_c(f) = 0 when a view
///   from c's pose (within kSameViewEye_m and kSameViewAxis_rad) measured f since f entered the
///   world model or last waited again. That view gave the recogniser and the classifier what c
///   would give; only another pose decides more. (Without this the planner went back and forth
///   between two poses for an object that neither shows well enough to recognise.)
/// - waiting(f): a world face measured (≥ L'.min_face_pixels in the planner's projection of the
///   world after a view) in fewer than two views since it entered the world model, or since the
///   scene last changed near it (a face added or deleted within kNearChange_m of it). A face seen
///   once is not confirmed (the arm that was there for one view, a new object's walls); a face
///   never measured is occluded. The working surface never waits (it has its cells).
/// - unrecognised(f): f is not the working surface and no confident hypothesis explains it (one
///   confirmed in PlannerParams::confident_views views: a hypothesis from one view is looked at again).
/// - predicted(g): a face of a hypothesis' placed model that no world face corresponds to by η (the
///   bottom, on the table, is left out, and so are a curved model's facets and any face no
///   reconstruction keeps, PlannerParams::min_face_area_m2), counted at pixels where it lies in front
///   of the world or within 1 cm behind it: where the missing walls are.
/// - unseen cells: kTableCell_m squares of the working surface (world x, y) that a measurable pixel
///   of the working surface falls in from c and no observed view measured.
/// - stale(f): a confirmed face no view measured in the last PlannerParams::stale_after_views
///   views. A removed object leaves faces that nothing marks as waiting until a view sees through
///   them: looking again at what was not looked at lately is how active vision finds them (the
///   paper: occluded faces stay; "if they are removed, this will still be captured later").
/// - ‖q_c − q_now‖₂: joint-space travel from the current configuration, radians.
///
/// The planner stops (Plan::stop) when no candidate scores `stop_score` or more (default half a
/// face) without its stale term: every face a reachable view can measure is confirmed, every object
/// it can see is recognised, the table it can see is covered. (Stale faces only choose among views
/// while there is a budget; every face goes stale again in time, so they cannot be a reason to go on.) Plan::reason says what is left that no reachable
/// view shows. A caller adds its own view budget.

#include <facet/brep/brep.hpp>
#include <facet/brep/database.hpp>
#include <facet/robot/reach.hpp>
#include <facet/scene/correspondence.hpp>
#include <facet/gpu/projector.hpp>
#include <facet/recog/recognizer.hpp>
#include <facet/sensor/camera.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace facet::nbv {

/// The working surface's cells (the unseen-cells term), metres.
inline constexpr double kTableCell_m = 0.05;
/// A change of the scene (a face added or deleted) this near a face's bounding box makes it wait again.
inline constexpr double kNearChange_m = 0.05;
/// Joint configurations closer than this (‖Δq‖₂, radians) are the same view.
inline constexpr double kSamePose_rad = 0.05;
/// A view taken within this of a candidate's pose (eye distance, metres; optical axis, radians) was
/// taken from that candidate: the reported pose of a view the planner chose differs by the arm's error.
inline constexpr double kSameViewEye_m = 0.02;
inline constexpr double kSameViewAxis_rad = 0.035;
/// A face counts as decided from a view with this many times the minimum face size in pixels.
inline constexpr int kDecidePixels = 4;

/// Which poses are candidates: eyes on rings around targets on the working surface, looking at them.
struct CandidateParams {
  int count = 64;              ///< candidates wanted (reachable ones; fewer when fewer are reachable)
  double height_min_m = 0.40;  ///< camera height above the working surface, band
  double height_max_m = 0.95;
  double tilt_min_deg = 10.0;  ///< optical axis from straight down, band
  double tilt_max_deg = 60.0;
  /// Targets on the working surface: a grid of target_grid × target_grid points over its inner
  /// `target_margin_m`-inset rectangle.
  int target_grid = 3;
  double target_margin_m = 0.15;
  std::uint64_t seed = 1;  ///< the order candidates are tried in (deterministic)
};

struct Candidate {
  std::string label;  ///< "c07"
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
  Eigen::VectorXd q_rad;                             ///< the joint angles that reach it (within the limits)
  Eigen::Vector3d target = Eigen::Vector3d::Zero();  ///< the working-surface point it looks at
};

/// Candidate views the arm reaches (robot::reachView: joint limits, 1 mm / 0.2°, the camera above the
/// collision margin), looking at the working surface from within the sensor's range (the target
/// between range_min + 0.15 m and range_max − 0.25 m away). `working_surface` is the table face (its
/// outer loop gives the targets, its plane the heights). Throws facet::Error when none is reachable
/// or the parameters are out of range (naming the field).
std::vector<Candidate> reachableCandidates(const robot::RobotSetup& robot, const brep::BRep& working_surface,
                                           const sensor::SensorLimits& limits, const CandidateParams& params = {});

/// The weights of the score (faces decided; 200 table cells, half of the simulation's table, are
/// worth one face).
struct ScoreWeights {
  double waiting = 1.0;
  /// An unrecognised face weighs like a waiting one: the loop ends when every object is recognised.
  double unrecognised = 1.0;
  double predicted = 1.0;
  double unseen_table = 0.005;  ///< per cell
  double stale = 0.5;
  double travel_per_rad = 0.05;
};

struct PlannerParams {
  /// The planner's images: the sensor's scaled by this (752 × 480 → 188 × 120 at 0.25).
  double scale = 0.25;
  ScoreWeights weights;
  double stop_score = 0.5;  ///< stop when no candidate scores this much
  /// A candidate whose eye is within this of a world face's bounding box (the working surface's
  /// excepted) is excluded: the camera would sit inside or against an object.
  double clearance_m = 0.10;
  scene::CorrespondenceParams eta;  ///< which world face explains a model face (predicted)
  int confident_views = 2;          ///< a hypothesis explains its faces once found in this many views
  int stale_after_views = 3;        ///< a confirmed face not measured in this many views is stale
  /// A hypothesis's model face is predicted only where, its border moved in by face_inset_m (what a
  /// reconstruction loses at a border), it keeps at least this area: the reconstruction drops smaller
  /// faces (recon::ReconstructParams::min_area_m2), so no view would make it present (a mug's
  /// handle, 8 mm strips).
  double min_face_area_m2 = 0.0008;
  double face_inset_m = 0.003;
};

/// One candidate's score and its terms (each weighted, in faces decided; total = sum − travel).
struct ScoreTerms {
  double waiting = 0, unrecognised = 0, predicted = 0, unseen_table = 0, stale = 0, travel = 0;
  double total = 0;
  bool excluded = false;  ///< too close to an object (PlannerParams::clearance_m): never chosen
  /// The arm is there now (within kSamePose_rad of q_now): the same view again would confirm what it
  /// saw once by the same measurement, so it is never chosen.
  bool current = false;
};

struct Plan {
  std::vector<ScoreTerms> scores;   ///< per candidate, in candidates() order
  std::optional<std::size_t> best;  ///< the chosen candidate (none when every one is excluded)
  bool stop = false;
  std::string reason;             ///< why it stops, or what the chosen view is for
  std::size_t waiting_faces = 0;  ///< world faces waiting for a decision
  std::size_t unrecognised_faces = 0;
  std::size_t stale_faces = 0;      ///< confirmed faces not measured lately
  std::size_t predicted_faces = 0;  ///< hypotheses' model faces the world lacks
  double unseen_table_share = 0;    ///< of the working surface's cells
  double render_ms = 0;             ///< projectMany of the world and of the predicted faces
  double score_ms = 0;              ///< the reduction on the CPU
};

/// What plan() reads besides the planner's own state.
struct PlanInputs {
  const brep::BRep& world;
  const std::vector<recog::Recognition>& recognitions;  ///< the recogniser's hypotheses (tracker.recognitions())
  const brep::ObjectDatabase& database;                 ///< the models they name
  Eigen::VectorXd q_now;                                ///< the arm's configuration now
};

/// Plans views over a fixed set of candidates; remembers which faces and table cells the views so
/// far measured (observe). Not thread-safe; one per exploration.
class Planner {
 public:
  /// @param sensor the real sensor (camera and limits); the planner renders at params.scale of it.
  /// @param projector renders the candidates (Vulkan: one submission for all; the CPU reference:
  ///   one projection each); it must outlive the planner.
  /// Throws facet::Error on an empty candidate list, a candidate whose joint angles are outside the
  /// limits or do not give its pose (robot::viewFromJoints with `robot`), or a scale outside (0, 1].
  Planner(PlannerParams params, std::vector<Candidate> candidates, const robot::RobotSetup& robot,
          const sensor::SensorConfig& sensor, gpu::Projector& projector);

  const std::vector<Candidate>& candidates() const { return candidates_; }
  const sensor::StereoCamera& camera() const { return camera_; }  ///< the planner's (scaled) camera
  const sensor::SensorLimits& limits() const { return limits_; }  ///< min_face_pixels scaled
  const PlannerParams& params() const { return params_; }

  /// After a view's update: the faces of `world_after` measured from T_world_cam count one view
  /// more (and remember the candidate at that pose, if any), and the working surface's cells
  /// measured from there are seen.
  void observe(const brep::BRep& world_after, const Eigen::Isometry3d& T_world_cam);
  /// The same, and first the faces near what the update changed (faces of `world_before` gone from
  /// `world_after`, faces new in it) start counting again from zero.
  void observe(const brep::BRep& world_before, const brep::BRep& world_after, const Eigen::Isometry3d& T_world_cam);
  /// How many views measured the face (0 for a face no observed view measured).
  int timesSeen(brep::FaceId face) const;

  /// Renders the world and the predicted faces from every candidate and scores them.
  Plan plan(const PlanInputs& inputs);

  /// The hypotheses' model faces the world lacks, placed in the world (what predicted(p) renders).
  brep::BRep predictedFaces(const PlanInputs& inputs) const;
  /// Whether a reconstruction can give face `face` (index) of `b` as a face: its area with its
  /// border moved in by params().face_inset_m is at least params().min_face_area_m2.
  bool reconstructable(const brep::BRep& b, std::size_t face) const;
  /// The reduction of plan() on projections made elsewhere (a peer rasteriser, e.g. the benchmark's
  /// Embree ray caster): world_views[k] and predicted_views[k] are φ(world) and φ(predicted) from
  /// candidate k with camera() and limits() (predicted_views may be empty when `predicted` is).
  /// Throws facet::Error on sizes that do not match.
  Plan score(const PlanInputs& inputs, const brep::BRep& predicted, const std::vector<scene::Projection>& world_views,
             const std::vector<scene::Projection>& predicted_views) const;

 private:
  struct FaceWeights {  // per world face (index), what deciding it is worth
    std::vector<double> waiting, unrecognised, stale;
    // The candidates whose pose measured the face since it entered or last waited again (null: none).
    std::vector<const std::vector<std::uint32_t>*> measured_from;
    brep::FaceId table = brep::kNoFace;
  };
  FaceWeights faceWeights(const PlanInputs& inputs, Plan& plan) const;
  static std::vector<Eigen::AlignedBox3d> obstaclesOf(const brep::BRep& world);
  double unseenTableShare() const;
  void ensureGrid(const brep::BRep& world);
  void scoreView(std::size_t c, const FaceWeights& weights, const brep::BRep& predicted,
                 const scene::Projection& world_view, const scene::Projection* predicted_view,
                 std::vector<std::uint32_t>& counted, ScoreTerms& terms) const;
  void describe(Plan& plan) const;  // stop and reason from the scores

  PlannerParams params_;
  std::vector<Candidate> candidates_;
  std::vector<Eigen::Isometry3d> poses_;
  sensor::StereoCamera camera_;
  sensor::SensorLimits limits_;
  gpu::Projector& projector_;
  struct Seen {
    int times = 0;                    // views that measured the face
    int last_view = 0;                // the last of them (views_ then)
    std::vector<std::uint32_t> from;  // the candidates at the poses of those views
  };
  std::map<brep::FaceId, Seen> seen_;
  int views_ = 0;     // views observed
  struct TableGrid {  // the working surface's cells (world x, y), 1 where a view measured it
    Eigen::Vector2d origin = Eigen::Vector2d::Zero();
    int nx = 0, ny = 0;
    std::vector<std::uint8_t> seen;
    long cell(const Eigen::Vector3d& p) const;  ///< its index, or -1 outside
  };
  TableGrid grid_;                                                // made from the first working surface seen
  std::vector<scene::Projection> world_views_, predicted_views_;  // reused from plan to plan
};

}  // namespace facet::nbv
