#pragma once
/// @file
/// Scenarios: a table with objects, a sequence of views, and the changes made before each view
/// (move, remove, add, an arm that appears for one view). Format in docs/simulation.md; the five
/// validation scenarios of the paper's section 4 and the five evaluation scenes are built in and
/// stored under data/scenarios/.

#include <facet/sim/pose_error.hpp>
#include <facet/sim/scene.hpp>

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace facet::sim {

/// Who gives the tracker its hypotheses in a run: the tracker's own recogniser stage (recog::Recognizer
/// on the world model) or the simulated one that reads the ground truth (SimulatedRecognizer).
enum class RecognizerKind { kFacet, kOracle };
/// "facet" or "oracle".
std::string_view recognizerName(RecognizerKind kind);
/// The kind named "facet" or "oracle"; throws facet::Error (kInvalidArgument) naming `context` and the
/// accepted names otherwise.
RecognizerKind parseRecognizerKind(const std::string& name, const std::string& context);

/// How a scenario's views are chosen: as listed (`facet run`, Runner::run), or the first as listed
/// and every later one by the view planner (`facet explore`, Runner::explore). "mode" in the file.
enum class ViewMode { kFixed, kPlanned };
/// "fixed" or "planned".
std::string_view viewModeName(ViewMode mode);
/// The mode named "fixed" or "planned"; throws facet::Error (kInvalidArgument) naming `context` otherwise.
ViewMode parseViewMode(const std::string& name, const std::string& context);

struct Change {
  enum class Op { kMove, kRemove, kAdd, kArm };
  Op op = Op::kMove;
  std::string object;                        ///< id of the object (move, remove, add)
  std::string model;                         ///< add: model name
  TablePose pose;                            ///< move, add: new pose
  Eigen::Vector2d arm_entry_xy{0.0, -0.45};  ///< arm: where it crosses the table edge (world x, y)
  Eigen::Vector2d arm_reach_xy{0.0, 0.0};    ///< arm: where the hand is
  double arm_height_m = 0.12;                ///< arm: hand height above the table
  ArmShape arm_shape = ArmShape::kBoxes;     ///< arm: "arm_shape" (boxes when not given, as files before it)
  bool arm_resting = false;                  ///< arm: "arm_resting", lying on the table
  std::string arm_holding;                   ///< arm: "arm_holding", a database model held in the hand
  std::string on;                            ///< move, add: the object it is put on ("on"); empty: the table
  ArmParams armParams() const;               ///< the arm fields as makeArm takes them
};

/// What a view must show, in terms of objects (the test of a validation scenario). Checked after the
/// view's update against the simulation's bookkeeping, not η (sim::checkExpectation in run.hpp): a
/// face is an object's when ≥ 70 % of its pixels were; "in view" is ≥ 100 measurable pixels in φ(W);
/// "a share" is at least half.
struct Expectation {
  std::vector<std::string> removed;    ///< a share of its faces in view in R, no face left in the world afterwards
  std::vector<std::string> occluded;   ///< a share of its faces in view in O, none in R, faces still in the world
  std::vector<std::string> validated;  ///< a share of its faces in view in V, none in R, faces still in the world
  std::vector<std::string> added;      ///< a share of its faces of C in A, faces in the world afterwards
  bool arm_added = false;              ///< a share of the arm's faces of C in A, and in the world afterwards
  bool arm_gone = false;               ///< no face of the arm is left in the world
  bool nothing_removed = false;        ///< R is empty
  bool empty() const;
};

struct ViewSpec {
  std::string label;
  /// Either eye + target (solved for joint angles) or joint angles q_deg; neither for a planned
  /// scenario's steps after the first (the planner picks those poses).
  std::optional<Eigen::Vector3d> eye;
  std::optional<Eigen::Vector3d> target;
  std::optional<Eigen::VectorXd> q_rad;
  std::vector<Change> changes;  ///< applied before the view is taken
  Expectation expect;
  bool hasPose() const;  ///< q_rad, or eye and target
};

struct Scenario {
  std::string name;
  std::string description;
  TableSpec table;
  std::vector<SceneObject> objects;  ///< initial scene
  /// kFixed: every view has a pose. kPlanned: views[0] has one; views[k], k >= 1, are steps that
  /// hold only the changes made before the k-th view, whose pose the planner picks.
  ViewMode mode = ViewMode::kFixed;
  std::vector<ViewSpec> views;
  std::optional<Eigen::Isometry3d> T_world_base;  ///< robot base; RobotSetup's default when empty
  /// "recognizer": "facet" | "oracle" in the file; overrides RunParams::recognizer when given.
  std::optional<RecognizerKind> recognizer;
  /// "pose_error": "none" | "robot" | {fields of PoseErrorParams} in the file; overrides
  /// RunParams::pose_error (and so `--pose-error`) when given, as "recognizer" does.
  std::optional<PoseErrorParams> pose_error;
};

/// Parses a scenario document; `context` (the file name) prefixes every error, which names the field.
Scenario parseScenario(const std::string& json_text, const std::string& context);
Scenario loadScenario(const std::filesystem::path& path);
std::string toJson(const Scenario& scenario);
void saveScenario(const Scenario& scenario, const std::filesystem::path& path);

/// Applies one change to the state (throws facet::Error naming the object on an unknown id, a
/// duplicate id on add, a pose that leaves the table or overlaps (touching, a gap of 0 or more, is
/// fine), a support that cannot carry it, or the removal or move of an object another stands on:
/// the scene refuses to let a stack fall; take the upper one away first).
void applyChange(SceneState& state, const Change& change, const brep::ObjectDatabase& database);

/// The scenario's scene before its first view: its objects, stacked ones at their supports' tops.
/// Throws facet::Error naming the scenario and the object ("objects[1] 'b' (box_tall) overlaps 'a'
/// (box_flat) by 1.0 mm") for one that leaves the table, overlaps another or cannot stand where it is.
SceneState initialState(const Scenario& scenario, const brep::ObjectDatabase& database);

/// The paper's five validation scenarios (section 4.2): unwanted_signal, removed, occluded_then_removed,
/// added, validated.
std::vector<Scenario> validationScenarios();

/// Evaluation scene `index` (0..4): 6–8 polyhedral objects drawn with `layout_seed`, six views, and
/// changes between them (an arm, moves, removals, additions); scenes 1..4 (eval_2..eval_5) then get
/// one or two curved objects (can, mug, bowl) clear of every placement, kept, moved, added or removed.
/// The stored data/scenarios/eval_*.json are these with layout_seed = index + 1 and default options.
struct EvaluationSceneOptions {
  /// The arm of view 1. kRound also draws, from the layout seed, whether it rests on the table
  /// (half of the scenes) and whether it holds an object (half), independently.
  ArmShape arm_shape = ArmShape::kBoxes;
  /// Objects put down touching another of the initial layout (gap 0–2 mm, drawn), and objects
  /// stacked on another's flat top; both drawn from the layout seed, after the layout. Changes never
  /// move or remove a support (the scene refuses that).
  int touching_pairs = 0;
  int stacks = 0;
};
Scenario evaluationScene(int index, const brep::ObjectDatabase& database, std::uint64_t layout_seed,
                         const EvaluationSceneOptions& options = {});

/// The standard viewing positions around the near half of the table (labels "front", "left",
/// "right", "top", "left_far", "right_far").
std::vector<ViewSpec> standardViews();

}  // namespace facet::sim
