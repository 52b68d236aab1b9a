// A scenario run's results as the reports read them: the recognition score's figures, whether the
// run passed, its JSON (result.json), and the JSON records the evaluation writes too
// (result_json.hpp).
#include "facet/sim/run.hpp"

#include <fmt/format.h>

#include <numbers>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/json_util.hpp"
#include "sim/result_json.hpp"

namespace facet::sim {

nlohmann::json detail::recognitionJson(const RecognitionScore& r) {
  return {{"hypotheses", r.hypotheses},
          {"right", r.right},
          {"present", r.present},
          {"recognisable", r.recognisable},
          {"found", r.found},
          {"found_early", r.found_early},
          {"precision", r.precision()},
          {"recall", r.recall()},
          {"recognisable_curved", r.recognisable_curved},
          {"found_curved", r.found_curved},
          {"present_curved", r.present_curved},
          {"claimed_curved", r.claimed_curved},
          {"recall_polyhedral", r.recallPolyhedral()},
          {"mean_translation_error_mm", 1e3 * r.meanTranslationError_m()},
          {"mean_rotation_error_deg", r.meanRotationError_rad() * 180.0 / std::numbers::pi}};
}

nlohmann::json detail::poseErrorJson(const PoseErrorStats& s) {
  return {{"views", s.views},
          {"mean_translation_mm", s.meanTranslation_mm()},
          {"max_translation_mm", s.translation_max_mm},
          {"mean_rotation_deg", s.meanRotation_deg()},
          {"max_rotation_deg", s.rotation_max_deg}};
}

nlohmann::json detail::poseErrorJson(const PoseErrorSummary& e) {
  nlohmann::json j = poseErrorJson(e.reported);
  j["level"] = e.level;
  if (e.runs > 0) {
    j["hand_eye_translation_mm"] = e.meanHandEyeTranslation_mm();
    j["hand_eye_rotation_deg"] = e.meanHandEyeRotation_deg();
  }
  j["integrated"] = poseErrorJson(e.integrated);
  return j;
}

namespace {

using detail::poseErrorJson;
using detail::recognitionJson;

nlohmann::json plannedJson(const PlannedView& p) {
  const nbv::ScoreTerms& t = p.terms;
  nlohmann::json j = {{"candidate", p.candidate}, {"candidate_index", p.candidate_index}, {"random", p.random}};
  if (p.random) return j;
  j["score"] = {{"waiting", t.waiting},     {"unrecognised", t.unrecognised},
                {"predicted", t.predicted}, {"unseen_table", t.unseen_table},
                {"stale", t.stale},         {"travel", t.travel},
                {"total", t.total}};
  const nbv::Plan& plan = p.plan;
  j["reason"] = plan.reason;
  j["stop_overruled"] = p.stopOverruled();
  j["waiting_faces"] = plan.waiting_faces;
  j["unrecognised_faces"] = plan.unrecognised_faces;
  j["predicted_faces"] = plan.predicted_faces;
  j["stale_faces"] = plan.stale_faces;
  j["unseen_table_share"] = plan.unseen_table_share;
  j["plan_ms"] = {{"render", plan.render_ms}, {"score", plan.score_ms}, {"total", p.planMs()}};
  return j;
}

}  // namespace

double RecognitionScore::precision() const {
  return hypotheses ? static_cast<double>(right) / static_cast<double>(hypotheses) : 1.0;
}
double RecognitionScore::recall() const {
  return recognisable ? static_cast<double>(found) / static_cast<double>(recognisable) : 1.0;
}
double RecognitionScore::recallPolyhedral() const {
  const std::size_t n = recognisable - recognisable_curved;
  return n ? static_cast<double>(found - found_curved) / static_cast<double>(n) : 1.0;
}
double RecognitionScore::meanTranslationError_m() const {
  return right ? translation_error_sum_m / static_cast<double>(right) : 0.0;
}
double RecognitionScore::meanRotationError_rad() const {
  return right ? rotation_error_sum_rad / static_cast<double>(right) : 0.0;
}

RecognitionScore& RecognitionScore::operator+=(const RecognitionScore& o) {
  hypotheses += o.hypotheses;
  right += o.right;
  present += o.present;
  recognisable += o.recognisable;
  found += o.found;
  found_early += o.found_early;
  recognisable_curved += o.recognisable_curved;
  found_curved += o.found_curved;
  present_curved += o.present_curved;
  claimed_curved += o.claimed_curved;
  translation_error_sum_m += o.translation_error_sum_m;
  rotation_error_sum_rad += o.rotation_error_sum_rad;
  return *this;
}

std::string describeRecognition(const RecognitionScore& r) {
  return fmt::format(
      "precision {:.2f} ({}/{}), recall {:.2f} ({}/{}), pose error {:.1f} mm {:.1f} deg; without the curved "
      "models recall {:.2f} ({}/{})",
      r.precision(), r.right, r.hypotheses, r.recall(), r.found, r.recognisable, 1e3 * r.meanTranslationError_m(),
      r.meanRotationError_rad() * 180.0 / std::numbers::pi, r.recallPolyhedral(), r.found - r.found_curved,
      r.recognisable - r.recognisable_curved);
}

RecognitionScore ScenarioResult::recognition() const {
  RecognitionScore sum;
  for (const auto& v : views) sum += v.recognition;
  return sum;
}

bool ScenarioResult::passed() const {
  for (const auto& v : views) {
    if (!v.failures.empty()) return false;
  }
  return true;
}

nlohmann::json ScenarioResult::toJson() const {
  nlohmann::json j;
  j["name"] = name;
  j["passed"] = passed();
  j["recognizer"] = std::string(recognizerName(recognizer));
  j["recognition"] = recognitionJson(recognition());
  j["final_world_faces"] = world.faces().size();
  j["pose_error"] = poseErrorJson(pose_error);
  if (!stopped.empty()) j["stopped"] = stopped;
  j["views"] = nlohmann::json::array();
  for (const auto& v : views) {
    nlohmann::json jv;
    jv["label"] = v.label;
    jv["view"] = v.view;
    std::vector<double> q;
    for (Eigen::Index k = 0; k < v.q_rad.size(); ++k) q.push_back(v.q_rad(k) * 180.0 / std::numbers::pi);
    jv["q_deg"] = q;
    jv["T_world_cam"] = json::fromPose(v.T_world_cam);
    jv["T_world_cam_true"] = json::fromPose(v.T_world_cam_true);
    jv["pose_error"] = {{"translation_mm", calib::translationErrorMm(v.T_world_cam_true, v.T_world_cam)},
                        {"rotation_deg", calib::rotationErrorDeg(v.T_world_cam_true, v.T_world_cam)}};
    jv["T_world_cam_integrated"] = json::fromPose(v.T_world_cam_integrated);
    jv["pose_error_integrated"] = {
        {"translation_mm", calib::translationErrorMm(v.T_world_cam_true, v.T_world_cam_integrated)},
        {"rotation_deg", calib::rotationErrorDeg(v.T_world_cam_true, v.T_world_cam_integrated)}};
    jv["cloud_points"] = v.cloud_points;
    jv["current_faces"] = v.current_faces;
    jv["world_faces_before"] = v.world_faces_before;
    jv["world_faces_after"] = v.world_faces_after;
    jv["added"] = v.added;
    jv["validated"] = v.validated;
    jv["removed"] = v.removed;
    jv["occluded"] = v.occluded;
    nlohmann::json owners_c = nlohmann::json::object(), owners_w = nlohmann::json::object();
    for (const auto& [id, o] : v.owners_current) owners_c[std::to_string(id)] = o;
    for (const auto& [id, o] : v.owners_world) owners_w[std::to_string(id)] = o;
    jv["owners_current"] = owners_c;
    jv["owners_world"] = owners_w;
    jv["deleted"] = v.deleted;
    jv["deletions"] = nlohmann::json::array();
    for (const auto& d : v.update.deleted) {
      nlohmann::json jd = {{"face", d.face}, {"rule", update::toString(d.rule)}};
      if (d.hypothesis) jd["hypothesis"] = *d.hypothesis;
      jv["deletions"].push_back(jd);
    }
    jv["inserted"] = v.update.inserted;
    jv["merged"] = v.update.merged;
    jv["not_inserted"] = nlohmann::json::array();
    for (const auto& [face, why] : v.update.not_inserted) jv["not_inserted"].push_back({{"face", face}, {"why", why}});
    jv["false_removals"] = nlohmann::json::array();
    for (const auto& fr : v.false_removals)
      jv["false_removals"].push_back(
          {{"face", fr.face}, {"owner", fr.owner}, {"rule", fr.rule}, {"area_m2", fr.area_m2}, {"share", fr.share}});
    jv["unrecorded_deletions"] = v.unrecorded_deletions;
    jv["cross_owner_merges"] = v.cross_owner_merges;
    jv["tally"] = nlohmann::json::object();
    for (const auto& [who, t] : v.tally)
      jv["tally"][who] = {{"in_view", t.in_view},
                          {"in_view_removed", t.in_view_removed},
                          {"in_view_validated", t.in_view_validated},
                          {"in_view_occluded", t.in_view_occluded},
                          {"removed", t.removed},
                          {"current", t.current},
                          {"added", t.added},
                          {"explained", t.explained},
                          {"after", t.after}};
    jv["hypotheses"] = v.hypotheses;
    jv["recognitions"] = v.recognitions;
    jv["recognition"] = recognitionJson(v.recognition);
    jv["ghost_faces"] = v.ghost_faces;
    jv["unexplained_faces"] = v.unexplained_faces;
    jv["failures"] = v.failures;
    jv["timings_ms"] = {{"capture", v.timings.capture_ms},  {"reconstruct", v.timings.reconstruct_ms},
                        {"project", v.timings.project_ms},  {"classify", v.timings.classify_ms},
                        {"update", v.timings.update_ms},    {"recognize", v.timings.recognize_ms},
                        {"pipeline", v.timings.pipeline_ms}};
    if (v.planned) jv["planned"] = plannedJson(*v.planned);
    j["views"].push_back(jv);
  }
  return j;
}

nlohmann::json toJson(const PlannedView& planned) { return plannedJson(planned); }

}  // namespace facet::sim
