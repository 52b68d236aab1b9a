// The hypotheses file: read with every field checked (nlohmann's get<> would throw its own exceptions,
// or wrap -1 and cut 1.5 to an ID), written in the same format.
#include <fmt/format.h>

#include <limits>

#include "core/json_util.hpp"
#include "facet/core/error.hpp"
#include "facet/scene/hypothesis.hpp"

namespace facet::scene {

namespace {

bool isScore(const nlohmann::json& score) {
  if (score.is_number()) return true;
  if (!score.is_object()) return false;
  for (const auto& value : score) {  // an object iterates over its values
    if (!value.is_number()) return false;
  }
  return true;
}

std::vector<Hypothesis> readHypotheses(const nlohmann::json& j, const std::filesystem::path& path) {
  if (!j.is_array())
    throw Error(fmt::format("{}: expected an array of hypotheses", path.string()), ErrorCode::kInvalidFile);
  std::vector<Hypothesis> out;
  out.reserve(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string ctx = fmt::format("{}: hypothesis #{}", path.string(), i);
    Hypothesis h;
    h.id = static_cast<std::uint32_t>(
        json::integer(json::field(j[i], "id", ctx), 0, std::numeric_limits<std::uint32_t>::max(), ctx + ": id"));
    const nlohmann::json& model = json::field(j[i], "model", ctx);
    if (!model.is_string()) throw Error(fmt::format("{}: 'model' must be a string", ctx), ErrorCode::kInvalidFile);
    h.model = model.get<std::string>();
    h.T_world_model = json::toPose(json::field(j[i], "T_world_model", ctx), ctx + ": T_world_model");
    // Older files and recognisers (`facet recognize`) give a score, as a number or an object of
    // numbers, and more keys ("views", "explained_faces", "details"); no rule reads them, so they
    // are ignored, but a score must still be one of the two.
    if (const auto it = j[i].find("score"); it != j[i].end() && !isScore(*it)) {
      throw Error(fmt::format("{}: 'score' must be a number or an object of numbers", ctx), ErrorCode::kInvalidFile);
    }
    out.push_back(std::move(h));
  }
  return out;
}

}  // namespace

std::vector<Hypothesis> loadHypotheses(const std::filesystem::path& path) {
  return readHypotheses(json::readFile(path), path);
}

std::string hypothesesToJson(const std::vector<Hypothesis>& hypotheses) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& h : hypotheses) {
    j.push_back({{"id", h.id}, {"model", h.model}, {"T_world_model", json::fromPose(h.T_world_model)}});
  }
  return j.dump(1);
}

void saveHypotheses(const std::vector<Hypothesis>& hypotheses, const std::filesystem::path& path) {
  json::writeFileAtomic(path, hypothesesToJson(hypotheses) + "\n");
}

}  // namespace facet::scene
