#pragma once
/// @file
/// A simulated object recogniser. It looks only at the world model: an object placement (present or
/// gone — a recogniser cannot know) is recognised once enough of its faces are in the world model,
/// and reported with a slightly wrong pose; sometimes it misses one. Also the ground-truth
/// ("manually validated") hypotheses of the evaluation.

#include <facet/brep/brep.hpp>
#include <facet/change/change.hpp>
#include <facet/sim/scene.hpp>
#include <facet/update/update.hpp>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace facet::sim {

/// The simulated recogniser's parameters (the oracle: hypotheses from the ground truth, RunParams::oracle).
struct OracleParams {
  int min_faces = 2;                ///< at least this many model faces η-matched in the world ...
  double min_area_fraction = 0.25;  ///< ... covering this share of the model's visible face area
  double miss_rate = 0.1;           ///< chance that a recognisable object is not reported in a view
  double position_sigma_m = 0.002;  ///< pose noise in the table plane (x, y)
  double yaw_sigma_rad = 0.005;     ///< pose noise about the table normal (≈ 0.3°)
};

/// η-matches of a placed object's faces in a B-Rep: the model faces (IDs of PlacedObject::faces_world)
/// with a partner, and their area.
struct ObjectMatch {
  std::vector<brep::FaceId> model_faces;
  double matched_area_m2 = 0.0;
  double total_area_m2 = 0.0;
};
ObjectMatch matchObject(const PlacedObject& placed, const brep::BRep& world, const scene::CorrespondenceParams& eta);

/// f(h) computed from the truth: faces of `world` explained (η) by a face of `placed`.
std::vector<brep::FaceId> explainedFaces(const PlacedObject& placed, const brep::BRep& world,
                                         const scene::CorrespondenceParams& eta);

class SimulatedRecognizer {
 public:
  explicit SimulatedRecognizer(OracleParams params = {}) : params_(params) {}
  /// Hypotheses for the placements whose faces are in `world`; `seed` drives misses and pose noise.
  /// Hypothesis IDs are stable per placement (object id and version).
  std::vector<scene::Hypothesis> recognize(const brep::BRep& world, const std::vector<PlacedObject>& candidates,
                                           const scene::CorrespondenceParams& eta, std::uint64_t seed);
  /// The exact hypotheses of the present objects (the evaluation's validated hypotheses).
  std::vector<scene::Hypothesis> groundTruth(const std::vector<PlacedObject>& present);
  /// Which placement a hypothesis ID stands for ("o3#1": object o3, version 1).
  std::string placementOf(std::uint32_t hypothesis_id) const;
  const OracleParams& params() const { return params_; }

 private:
  std::uint32_t idOf(const PlacedObject& p);
  OracleParams params_;
  std::map<std::string, std::uint32_t> ids_;
};

}  // namespace facet::sim
