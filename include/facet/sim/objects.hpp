#pragma once
/// @file
/// The object database of the simulation: 25 polyhedral objects as in the paper's setup (few and many
/// faces, symmetric and not, convex and concave, faces with holes, many-sided prisms for round parts),
/// and 3 curved ones (a can, a mug, a bowl: 32–40 facets around) that the reconstruction segments
/// differently from view to view, as real curved surfaces are (issue 13).
///
/// Object frame: the object rests on the plane z = 0 (its bottom face lies there, normal −z) and
/// extends to +z; the footprint is roughly centred on the z axis. Metres.

#include <facet/brep/brep.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace facet::sim {

struct ObjectModel {
  std::string name;         ///< unique; the file stem under data/objects/
  std::string description;  ///< one line for people ("L-block, concave, asymmetric")
  brep::BRep brep;          ///< closed solid in the object frame, bottom face included
  double radius_m = 0.0;    ///< radius of the footprint's bounding circle about the z axis
  double height_m = 0.0;    ///< top of the object above z = 0
  /// A finely tessellated curved object (can, mug, bowl). The evaluation scenes draw their random
  /// objects from the others only, so adding curved models did not reshuffle the stored scenes.
  bool curved = false;
};

/// The 28 objects (25 polyhedral, then can, mug, bowl), built from shapes::prism / box and planar
/// facets (deterministic; what data/objects/ holds).
std::vector<ObjectModel> builtinObjects();

/// Writes one `<name>.json` B-Rep file per object and an `index.json` ({"objects": [{"name",
/// "description", "faces", "radius_m", "height_m", "curved" (only when true)}]}) into `folder`.
void saveObjects(const std::vector<ObjectModel>& objects, const std::filesystem::path& folder);

/// Reads a folder written by saveObjects (index.json first, then every listed B-Rep). Throws
/// facet::Error naming the file on a missing or invalid model.
std::vector<ObjectModel> loadObjects(const std::filesystem::path& folder);

/// The object with this name; throws facet::Error listing nothing more than the unknown name.
const ObjectModel& findObject(const std::vector<ObjectModel>& objects, const std::string& name);

/// The faces of `model` that can be seen when it rests on the table: all but the bottom face(s)
/// (normal −z in the plane z = 0), with their IDs kept.
std::vector<brep::FaceInput> visibleFaceInputs(const brep::BRep& model);

/// Default data folder: $FACET_DATA_DIR, else the source tree's data/ (compiled in), else ./data.
std::filesystem::path defaultDataDir();

}  // namespace facet::sim
