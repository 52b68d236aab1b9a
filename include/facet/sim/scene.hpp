#pragma once
/// @file
/// Simulated table scenes: the table (working surface: centred at the world origin, top in the plane
/// z = 0, normal +z), objects of the database resting on it without overlap, and an optional unwanted
/// signal (a human arm entering from a table edge: boxes, or a round forearm and hand that may rest
/// on the table and hold an object). Objects may touch (gaps of 0 or more) and stand on each other's
/// flat tops. World frame, metres.

#include <facet/brep/brep.hpp>
#include <facet/brep/database.hpp>
#include <facet/brep/geometry.hpp>
#include <facet/sim/objects.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace facet::sim {

/// Pose of an object on the table: position of its frame's origin and rotation about +z. `z_m` is the
/// height of its frame above the table top: 0 on the table, the support's top for a stacked object
/// (set from SceneObject::on by settleStacks, never read from a file).
struct TablePose {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  double z_m = 0.0;
  Eigen::Isometry3d T_world_object() const;
};

struct SceneObject {
  std::string id;     ///< unique in the scenario ("a", "obj3")
  std::string model;  ///< name in the object database
  TablePose pose;
  std::uint32_t version = 0;  ///< bumped by every move, so old and new placements are told apart
  /// The object it stands on (its footprint within that one's flat top face); empty: the table.
  std::string on;
};

/// The simulated arm's shape: two boxes (forearm and hand, the original stand-in) or a round arm: a
/// 14-sided forearm tapering from Ø 80 mm at the table edge to Ø 60 mm at the wrist, and a flat
/// 12-sided elliptic hand (100 × 85 × 30 mm).
enum class ArmShape { kBoxes, kRound };
std::string_view armShapeName(ArmShape shape);  ///< "boxes", "round"
/// The shape named "boxes" or "round"; throws facet::Error naming `context` and the names otherwise.
ArmShape parseArmShape(const std::string& name, const std::string& context);

/// Where the arm is and what it does, world frame, metres.
struct ArmParams {
  Eigen::Vector2d entry_xy{0.0, -0.45};  ///< where it crosses the table edge (on or beyond it)
  Eigen::Vector2d reach_xy{0.0, 0.0};    ///< where the hand's tip is; at least 0.15 m from entry_xy
  double height_m = 0.12;                ///< the hand's bottom above the table (not resting)
  ArmShape shape = ArmShape::kBoxes;
  /// The forearm and hand lie on the table (their bottoms in z = 0) instead of floating at height_m
  /// and sloping up towards the edge.
  bool resting = false;
  /// A database model held at the hand's tip (standing on the table when resting), yawed with the
  /// arm; empty: nothing held.
  std::string holding;
};

/// The unwanted signal: a human arm reaching in over a table edge, as world-frame faces. Each part
/// (forearm, hand, held object) is a closed solid except for faces lying on the table (resting).
struct Arm {
  std::vector<brep::FaceInput> faces;  ///< forearm and hand, then the held object's faces
  std::size_t held_faces = 0;          ///< how many of `faces`, at the end, are the held object's
  std::string holding;                 ///< the held model ("" none)
  Eigen::Isometry3d T_world_held = Eigen::Isometry3d::Identity();
  /// Resting: the table area each part covers (convex hulls, the held object's footprint).
  std::vector<brep::Polygon2> footprint;
};

/// The arm of `params`. Throws facet::Error naming the field for a reach under 0.15 m, a height that
/// is negative or not finite, or a held model not in `database`.
Arm makeArm(const ArmParams& params, const brep::ObjectDatabase& database);
/// The boxes arm floating `height_m` above the table (the original form).
Arm makeArm(const Eigen::Vector2d& entry_xy, const Eigen::Vector2d& reach_xy, double height_m = 0.12);

struct TableSpec {
  double size_x_m = 1.2;
  double size_y_m = 0.8;
};

/// What is physically there when a view is taken.
struct SceneState {
  TableSpec table;
  /// Stacked objects (SceneObject::on) hold their support's top in pose.z_m (settleStacks).
  std::vector<SceneObject> objects;
  std::optional<Arm> arm;
};

/// One placement of an object (an object moved twice has three), in the world frame.
struct PlacedObject {
  std::string object;
  std::string model;
  std::uint32_t version = 0;
  Eigen::Isometry3d T_world_object = Eigen::Isometry3d::Identity();
  brep::BRep faces_world;  ///< the model's faces without its bottom, placed (model face IDs kept)
};
PlacedObject place(const SceneObject& object, const brep::ObjectDatabase& database);

/// Who a face of the rendered scene belongs to. The arm's faces and those of the object it holds are
/// all the arm's (kArm, `object` "arm"; a held object's keep their model face in `model_face`): the
/// held thing is part of the unwanted signal, comes and leaves with it, and is never a placement.
struct FaceOwner {
  enum class Kind { kTable, kObject, kArm };
  Kind kind = Kind::kTable;
  std::string object;  ///< object id for kObject
  std::uint32_t version = 0;
  brep::FaceId model_face = brep::kNoFace;
};

/// The scene as one B-Rep for the sensor (table face ID 0, object faces 1000·(k+1) + model face ID
/// for the k-th object, arm faces from 900000, the held object's after them), with the owner of
/// every face.
struct TruthScene {
  brep::BRep brep;
  std::map<brep::FaceId, FaceOwner> owner;
  std::vector<PlacedObject> objects;  ///< present objects, in SceneState order
};
/// Throws facet::Error on an unknown model, an object off the table, overlapping another or not
/// standing on its support (settleStacks), or a resting arm lying on an object.
TruthScene buildTruth(const SceneState& state, const brep::ObjectDatabase& database);

/// The table top as a face input (world frame), as the tracker and the reconstruction know it.
brep::FaceInput tableFace(const TableSpec& table);

struct PlacementParams {
  double clearance_m = 0.02;  ///< gap between the bounding circles of two objects
  double border_m = 0.05;     ///< gap to the table edge
  /// Region objects are put into (where the views see them well), world x/y, metres.
  Eigen::Vector2d region_min{-0.40, -0.12};
  Eigen::Vector2d region_max{0.40, 0.30};
  int attempts = 400;
};

/// Footprints may share this much depth and still count as touching, not interpenetrating (metres):
/// the polygon booleans' rounding, far below the 1 mm a scenario can state.
inline constexpr double kTouchTolerance_m = 5e-5;

/// Why `model` at `pose` (its z_m included) cannot be there: it leaves the table (beyond
/// params.border_m), comes within params.clearance_m of another object's bounding circle, or with
/// clearance 0 its footprint overlaps another's by more than kTouchTolerance_m while their heights
/// overlap ("overlaps 'a' (box_flat) by 1.0 mm"); objects at other levels (a stack) do not meet.
/// Every object but `ignore_id` counts. Empty when it is free; touching (gap ≥ 0) is free.
std::string placementConflict(const SceneState& state, const brep::ObjectDatabase& database, const std::string& model,
                              const TablePose& pose, const PlacementParams& params = {},
                              const std::string& ignore_id = "");
/// The first object of `state` that conflicts with the others or the table edge where a scenario may
/// put it (touching allowed: no border, no clearance), and why; none when every placement holds.
std::optional<std::pair<std::size_t, std::string>> firstPlacementConflict(const SceneState& state,
                                                                          const brep::ObjectDatabase& database);
/// True when placementConflict finds none.
bool isFree(const SceneState& state, const brep::ObjectDatabase& database, const std::string& model,
            const TablePose& pose, const PlacementParams& params = {}, const std::string& ignore_id = "");

/// Sets z_m of every stacked object (SceneObject::on) to its support's top, supports first. Throws
/// facet::Error naming the object for an unknown or circular support, a support without a flat top
/// face at its full height, or a footprint not within that top face.
void settleStacks(SceneState& state, const brep::ObjectDatabase& database);

/// The pose at which `model`, turned to `yaw_rad`, stands `gap_m` (≥ 0) from the footprint of object
/// `next_to`, on the side `direction_rad` points to (world, about +z) from that object's centre:
/// slid towards it until their footprints are gap_m apart. On the table (z 0). Throws facet::Error
/// for an unknown object or a negative gap.
TablePose touchingPose(const SceneState& state, const brep::ObjectDatabase& database, const std::string& model,
                       double yaw_rad, const std::string& next_to, double direction_rad, double gap_m);

/// The smallest distance between the footprints of two objects in the table plane (0 where they
/// touch or overlap), metres.
double footprintDistance(const brep::ObjectDatabase& database, const SceneObject& a, const SceneObject& b);

/// A free pose for `model` drawn from `seed` (deterministic); std::nullopt when none was found.
std::optional<TablePose> freePose(const SceneState& state, const brep::ObjectDatabase& database,
                                  const std::string& model, std::uint64_t seed, const PlacementParams& params = {},
                                  const std::string& ignore_id = "");

/// `count` distinct models placed without overlap, ids "o0", "o1", ...; throws facet::Error when
/// they do not fit.
std::vector<SceneObject> randomObjects(const brep::ObjectDatabase& database, int count, std::uint64_t seed,
                                       const TableSpec& table = {}, const PlacementParams& params = {});

}  // namespace facet::sim
