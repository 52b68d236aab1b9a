#pragma once
/// @file
/// The object database of the simulation: 25 polyhedral objects as in the paper's setup (few and many
/// faces, symmetric and not, convex and concave, faces with holes, many-sided prisms for round parts),
/// and 3 curved ones (a can, a mug, a bowl: 32–40 facets around) that the reconstruction segments
/// differently from view to view, as real curved surfaces are.
///
/// Object frame: the object rests on the plane z = 0 (its bottom face lies there, normal −z) and
/// extends to +z; the footprint is roughly centred on the z axis. Metres.

#include <facet/brep/brep.hpp>
#include <facet/brep/database.hpp>

#include <filesystem>
#include <vector>

namespace facet::sim {

/// The 28 objects (25 polyhedral, then can, mug, bowl), built from shapes::prism / box and planar
/// facets (deterministic; what data/objects/ holds, written by ObjectDatabase::save).
brep::ObjectDatabase builtinObjects();

/// The faces of `model` that can be seen when it rests on the table: all but the bottom face(s)
/// (normal −z in the plane z = 0), with their IDs kept.
std::vector<brep::FaceInput> visibleFaceInputs(const brep::BRep& model);

/// Default data folder: $FACET_DATA_DIR, else the source tree's data/ (compiled in), else ./data.
std::filesystem::path defaultDataDir();

}  // namespace facet::sim
