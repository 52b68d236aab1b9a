// The recognition file: the hypotheses format (scene::loadHypotheses reads it) with the scores.
#include "core/json_util.hpp"
#include "facet/recog/recognizer.hpp"

namespace facet::recog {

nlohmann::json recognitionsToJson(const std::vector<Recognition>& recognitions) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& r : recognitions) {
    const Score& s = r.score;
    j.push_back({{"id", r.hypothesis.id},
                 {"model", r.hypothesis.model},
                 {"T_world_model", json::fromPose(r.hypothesis.T_world_model)},
                 {"score", s.coverage},
                 {"views", r.views},
                 {"explained_faces", r.explained_faces},
                 {"details",
                  {{"coverage", s.coverage},
                   {"explained_area_m2", s.explained_area_m2},
                   {"explained_model_faces", s.explained_model_faces},
                   {"violation", s.violation},
                   {"see_through", s.see_through},
                   {"seen_samples", s.seen_samples},
                   {"rms_m", s.rms_m},
                   {"on_table", s.on_table}}}});
  }
  return j;
}

std::vector<scene::Hypothesis> hypothesesOf(const std::vector<Recognition>& recognitions) {
  std::vector<scene::Hypothesis> out;
  out.reserve(recognitions.size());
  for (const auto& r : recognitions) out.push_back(r.hypothesis);
  return out;
}

}  // namespace facet::recog
