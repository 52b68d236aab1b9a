#pragma once
/// @file
/// The object database: the model B-Reps a recogniser places and the update's hypotheses name, by
/// name, in their object frame (the object rests on the plane z = 0 and extends to +z; metres).
///
/// Models stay in the order they were added (or listed in the folder): the simulation's random draws
/// index the list, so reordering it would change every scene.

#include <facet/brep/brep.hpp>

#include <cstddef>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace facet::brep {

struct ObjectModel {
  std::string name;         ///< unique in its database; the file stem of its B-Rep file
  std::string description;  ///< one line for people ("L-block, concave, asymmetric"); may be empty
  BRep brep;                ///< closed solid in the object frame, bottom face included
  double radius_m = 0.0;    ///< radius of the footprint's bounding circle about the z axis
  double height_m = 0.0;    ///< top of the object above z = 0
  /// A finely tessellated curved object (can, mug, bowl). The simulation's evaluation scenes draw
  /// their random objects from the others only.
  bool curved = false;

  /// A model with radius_m and height_m computed from the B-Rep's vertices.
  static ObjectModel fromBRep(std::string name, BRep brep, std::string description = {}, bool curved = false);
};

class ObjectDatabase {
 public:
  using const_iterator = std::vector<ObjectModel>::const_iterator;

  /// Reads a folder. With an `index.json` (the format save writes): the models it lists, in its
  /// order, each B-Rep checked with validate(). Without one: every `*.json` B-Rep file, sorted by
  /// file name, named by its stem (no description, not curved). Throws facet::Error
  /// (ErrorCode::kInvalidFile) naming the folder or file on anything it cannot read.
  static ObjectDatabase load(const std::filesystem::path& folder);
  /// Writes one `<name>.json` B-Rep file per model and an `index.json` ({"objects": [{"name",
  /// "description", "faces", "radius_m", "height_m", "curved" (only when true)}]}) into `folder`.
  void save(const std::filesystem::path& folder) const;

  /// Appends a model; throws facet::Error on an empty name or one the database holds already.
  void add(ObjectModel model);
  /// The model with this name, or nullptr.
  const ObjectModel* find(const std::string& name) const;
  /// The model with this name; throws facet::Error naming it when absent.
  const ObjectModel& at(const std::string& name) const;
  /// The index-th model in insertion order (unchecked, like std::vector).
  const ObjectModel& operator[](std::size_t index) const { return models_[index]; }

  std::size_t size() const { return models_.size(); }
  bool empty() const { return models_.empty(); }
  std::vector<std::string> names() const;  ///< in insertion order
  const_iterator begin() const { return models_.begin(); }
  const_iterator end() const { return models_.end(); }

 private:
  std::vector<ObjectModel> models_;
  std::map<std::string, std::size_t> by_name_;  // name → position in models_
};

}  // namespace facet::brep
