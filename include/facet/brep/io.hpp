#pragma once
/// @file
/// Reading and writing B-Reps. The JSON format (docs/brep_format.md) is versioned and round-trips
/// exactly; PLY (per-face colours, for MeshLab / Open3D) and OBJ are for looking at a model.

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

/// A distinct, stable colour per face ID (RGB), shared by every picture facet writes.
std::array<std::uint8_t, 3> faceColor(FaceId id);

}  // namespace facet::brep
