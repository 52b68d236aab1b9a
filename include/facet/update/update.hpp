#pragma once
/// @file
/// Handling changes (paper 3.5): merge V and A into the world model, keep O, delete R by a policy.

#include <facet/brep/brep.hpp>
#include <facet/brep/database.hpp>
#include <facet/change/change.hpp>

#include <map>
#include <string>
#include <vector>

namespace facet::update {

/// An object hypothesis h = (model, T_world_model, score), supplied by the caller (a recogniser).
struct Hypothesis {
  std::uint32_t id = 0;
  std::string model;                                          ///< name in the object database
  Eigen::Isometry3d T_world_model = Eigen::Isometry3d::Identity();
  double score = 1.0;
};

/// Hypotheses file (`facet update --hypotheses`): a JSON array of {"id": unsigned 32-bit integer,
/// "model": name, "T_world_model": 4 × 4 rigid pose, "score": number (optional, 1 if absent)}.
/// Throws facet::Error naming the file, the entry and the field for anything else.
std::vector<Hypothesis> loadHypotheses(const std::filesystem::path& path);
/// The same format; loadHypotheses(save(h)) gives h back (poses to 17 digits).
std::string hypothesesToJson(const std::vector<Hypothesis>& hypotheses);
void saveHypotheses(const std::vector<Hypothesis>& hypotheses, const std::filesystem::path& path);

enum class DeletionPolicy {
  kPaper,         ///< by hypotheses (D_H0 + D_H1), else by neighbour closure (D_H̄j) up to the table
  kRemovedOnly,   ///< delete exactly R
  kRings,         ///< R plus its neighbours up to `rings` rings away (table excluded)
  kAging,         ///< R is not deleted at once: a face not validated for `aging_views` views (or
                  ///< `aging_seconds`) while it should have been visible is dropped
};

const char* toString(DeletionPolicy p);
DeletionPolicy deletionPolicyFromString(const std::string& name);  ///< "paper", "removed-only", "rings", "aging"

struct UpdateParams {
  DeletionPolicy policy = DeletionPolicy::kPaper;
  int rings = 1;
  int aging_views = 3;
  double aging_seconds = 0.0;  ///< 0: views only
  /// Neighbour closure (and rings) also step to faces whose boundary comes within this distance
  /// (metres), for faces the reconstruction left unconnected; 0: shared edges only, as the paper.
  double closure_gap_m = 0.005;
  /// Snap tolerance when inserting added faces and rebuilding adjacency, metres.
  double snap_tol_m = 2e-3;
  /// Check validate() after every update (throws, leaving the world as it was, on a violation).
  bool validate = true;
};

/// Why a face left the world model.
struct Deletion {
  brep::FaceId face = brep::kNoFace;
  std::string rule;  ///< "R", "D_H0", "D_H1", "D_Hbar", "ring", "aging", "merged"
  std::optional<std::uint32_t> hypothesis;
};

struct UpdateResult {
  brep::BRep world;
  std::vector<Deletion> deleted;
  std::vector<brep::FaceId> merged;    ///< world faces that absorbed a partner
  std::vector<brep::FaceId> inserted;  ///< IDs given to added faces
  std::vector<std::uint32_t> dropped_hypotheses;
  /// Added faces left out because they overlap a face of the world (a duplicate surface), and why.
  std::vector<std::pair<brep::FaceId, std::string>> not_inserted;
};

/// Per-face bookkeeping kept across views (aging and certainty).
struct FaceHistory {
  std::uint32_t last_validated_view = 0;
  double last_validated_time_s = 0.0;
  std::uint32_t missed_views = 0;  ///< views in which the face was in R without being deleted
};

/// f(h): the world faces that the placed model's faces explain by η.
std::vector<brep::FaceId> facesOfHypothesis(const brep::BRep& world, const brep::BRep& model_in_world,
                                            const change::CorrespondenceParams& eta);

/// One update step. Pure: returns the new world; `history` is updated in place only on success.
UpdateResult updateWorld(const brep::BRep& world, const brep::BRep& current, const change::ChangeSet& changes,
                         const std::vector<Hypothesis>& hypotheses, const brep::ObjectDatabase& database,
                         const UpdateParams& params, const change::CorrespondenceParams& eta,
                         std::map<brep::FaceId, FaceHistory>& history, std::uint32_t view, double time_s);

}  // namespace facet::update
