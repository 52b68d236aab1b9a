#pragma once
/// @file
/// Reading and writing B-Reps. The JSON format (docs/brep_format.md) is versioned and round-trips
/// exactly; PLY (per-face colours, for MeshLab / Open3D) and OBJ are for looking at a model, STL for CAD
/// tools. Meshes are read back into B-Reps by importMesh (mesh_import.hpp).

#include <facet/brep/brep.hpp>

#include <array>
#include <filesystem>
#include <string>

namespace facet::brep {

/// Current version of the JSON format written by toJson / save.
inline constexpr int kJsonFormatVersion = 1;

std::string toJson(const BRep& brep);
/// Parses a B-Rep; throws facet::Error naming the field or face on a malformed, truncated or
/// wrong-version document.
BRep fromJson(const std::string& text, const BuildParams& params = {});

/// Writes atomically (temporary file + rename): a crash leaves either the old or the new file.
void save(const BRep& brep, const std::filesystem::path& path);
BRep load(const std::filesystem::path& path, const BuildParams& params = {});

void exportPly(const BRep& brep, const std::filesystem::path& path);
void exportObj(const BRep& brep, const std::filesystem::path& path);
/// Binary STL (little-endian, float32 metres): every face triangulated as exportObj does, each
/// triangle with its face's outward normal; what CAD tools and slicers read, and what importMesh
/// (mesh_import.hpp) reads back into the same faces. Throws facet::Error (kInvalidFile) when the file
/// cannot be written.
void exportStl(const BRep& brep, const std::filesystem::path& path);

/// A distinct, stable colour per face ID (RGB), shared by every picture facet writes.
std::array<std::uint8_t, 3> faceColor(FaceId id);

}  // namespace facet::brep
