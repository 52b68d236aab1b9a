#pragma once
/// @file
/// Simulated table scenes: the table (working surface: centred at the world origin, top in the plane
/// z = 0, normal +z), objects of the database resting on it without overlap, and an optional unwanted
/// signal (a human arm: boxes entering from a table edge). World frame, metres.

#include <facet/brep/brep.hpp>
#include <facet/brep/database.hpp>
#include <facet/sim/objects.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace facet::sim {

/// Pose of an object on the table: position of its frame's origin and rotation about +z.
struct TablePose {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  Eigen::Isometry3d T_world_object() const;
};

struct SceneObject {
  std::string id;            ///< unique in the scenario ("a", "obj3")
  std::string model;         ///< name in the object database
  TablePose pose;
  std::uint32_t version = 0; ///< bumped by every move, so old and new placements are told apart
};

/// The unwanted signal: boxes in the air (forearm and hand) reaching in over a table edge.
struct Arm {
  std::vector<Eigen::Vector3d> size_m;          ///< per box
  std::vector<Eigen::Isometry3d> T_world_box;   ///< per box; box frame as shapes::box (base at z = 0)
};

/// An arm entering at `entry_xy` (a point on or beyond the table edge) and reaching to `reach_xy`,
/// `height_m` above the table at the hand, sloping up towards the edge.
Arm makeArm(const Eigen::Vector2d& entry_xy, const Eigen::Vector2d& reach_xy, double height_m = 0.12);

struct TableSpec {
  double size_x_m = 1.2;
  double size_y_m = 0.8;
};

/// What is physically there when a view is taken.
struct SceneState {
  TableSpec table;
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

/// Who a face of the rendered scene belongs to.
struct FaceOwner {
  enum class Kind { kTable, kObject, kArm };
  Kind kind = Kind::kTable;
  std::string object;         ///< object id for kObject
  std::uint32_t version = 0;
  brep::FaceId model_face = brep::kNoFace;
};

/// The scene as one B-Rep for the sensor (table face ID 0, object faces 1000·(k+1) + model face ID
/// for the k-th object, arm faces from 900000), with the owner of every face.
struct TruthScene {
  brep::BRep brep;
  std::map<brep::FaceId, FaceOwner> owner;
  std::vector<PlacedObject> objects;  ///< present objects, in SceneState order
};
/// Throws facet::Error on an unknown model or an object off the table or overlapping another.
TruthScene buildTruth(const SceneState& state, const brep::ObjectDatabase& database);

/// The table top as a face input (world frame), as the tracker and the reconstruction know it.
brep::FaceInput tableFace(const TableSpec& table);

struct PlacementParams {
  double clearance_m = 0.02;   ///< gap between the bounding circles of two objects
  double border_m = 0.05;      ///< gap to the table edge
  /// Region objects are put into (where the views see them well), world x/y, metres.
  Eigen::Vector2d region_min{-0.40, -0.12};
  Eigen::Vector2d region_max{0.40, 0.30};
  int attempts = 400;
};

/// True when `model` at `pose` stays inside the table and clear of every object but `ignore_id`.
bool isFree(const SceneState& state, const brep::ObjectDatabase& database, const std::string& model,
            const TablePose& pose, const PlacementParams& params = {}, const std::string& ignore_id = "");

/// A free pose for `model` drawn from `seed` (deterministic); std::nullopt when none was found.
std::optional<TablePose> freePose(const SceneState& state, const brep::ObjectDatabase& database,
                                  const std::string& model, std::uint64_t seed, const PlacementParams& params = {},
                                  const std::string& ignore_id = "");

/// `count` distinct models placed without overlap, ids "o0", "o1", ...; throws facet::Error when
/// they do not fit.
std::vector<SceneObject> randomObjects(const brep::ObjectDatabase& database, int count, std::uint64_t seed,
                                       const TableSpec& table = {}, const PlacementParams& params = {});

}  // namespace facet::sim
