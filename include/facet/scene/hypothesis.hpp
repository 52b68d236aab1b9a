#pragma once
/// @file
/// Object hypotheses: what a recogniser believes is on the table (a model of the object database at a
/// pose), and their file. The recogniser (recog) produces them, the update's deletion rules (update)
/// and the view planner (nbv) read them.

#include <Eigen/Geometry>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace facet::scene {

/// An object hypothesis h = (model, T_world_model), supplied by the caller (a recogniser). The paper's
/// score is not kept: no rule of the update reads it.
struct Hypothesis {
  std::uint32_t id = 0;
  std::string model;  ///< name in the object database
  Eigen::Isometry3d T_world_model = Eigen::Isometry3d::Identity();
};

/// Hypotheses file (`facet update --hypotheses`): a JSON array of {"id": unsigned 32-bit integer,
/// "model": name, "T_world_model": 4 × 4 rigid pose}; a "score" (a number or an object) from older
/// files or a recogniser, and any other key (`facet recognize` adds "views", "explained_faces",
/// "details"), is accepted and ignored. Throws facet::Error (kInvalidFile) naming the file, the entry
/// and the field for anything else.
std::vector<Hypothesis> loadHypotheses(const std::filesystem::path& path);
/// The same format; loadHypotheses(save(h)) gives h back (poses to 17 digits).
std::string hypothesesToJson(const std::vector<Hypothesis>& hypotheses);
void saveHypotheses(const std::vector<Hypothesis>& hypotheses, const std::filesystem::path& path);

}  // namespace facet::scene
