// The paper's evaluation (section 4.1): the comparison of a dynamic run with the static run of its
// final scene (η between the two worlds, and what the bookkeeping tells), the loop over scenes and
// seeds that evaluate and evaluateExplore share, its JSON, its verdict and the paper's tables.
#include "facet/sim/run.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <numeric>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "sim/result_json.hpp"
#include "sim/run_internal.hpp"
#include "sim/truth.hpp"

namespace facet::sim {

Comparison& Comparison::operator+=(const Comparison& o) {
  dynamic_faces += o.dynamic_faces;
  static_faces += o.static_faces;
  matched_dynamic += o.matched_dynamic;
  matched_static += o.matched_static;
  unmatched_dynamic += o.unmatched_dynamic;
  unmatched_static += o.unmatched_static;
  residual += o.residual;
  residual_dynamic += o.residual_dynamic;
  residual_static += o.residual_static;
  ghost_faces += o.ghost_faces;
  missing_faces += o.missing_faces;
  unexplained_faces += o.unexplained_faces;
  false_removals += o.false_removals;
  unrecorded_deletions += o.unrecorded_deletions;
  found_dynamic += o.found_dynamic;
  found_static += o.found_static;
  their_dynamic_residual += o.their_dynamic_residual;
  their_dynamic_missing += o.their_dynamic_missing;
  our_dynamic_residual += o.our_dynamic_residual;
  our_dynamic_missing += o.our_dynamic_missing;
  their_own_residual += o.their_own_residual;
  their_own_missing += o.their_own_missing;
  their_found_dynamic += o.their_found_dynamic;
  their_found_static += o.their_found_static;
  notes.insert(notes.end(), o.notes.begin(), o.notes.end());
  return *this;
}

namespace {

using detail::inFinalScene;
using detail::kOwnerPixelShareMin;
using detail::placementName;
using detail::poseErrorJson;
using detail::recognitionJson;

bool maybe(const brep::Face& f, const brep::Face& g, const scene::CorrespondenceParams& eta) {
  if (f.plane.normal.dot(g.plane.normal) < std::cos(eta.normal_angle_max_rad)) return false;
  return std::abs(f.plane.signedDistance(g.centroid)) <= eta.plane_distance_max_m ||
         std::abs(g.plane.signedDistance(f.centroid)) <= eta.plane_distance_max_m;
}

bool matchesAny(const brep::Face& f, const brep::BRep& fb, const brep::BRep& other,
                const scene::CorrespondenceParams& eta) {
  for (const auto& g : other.faces()) {
    if (maybe(f, g, eta) && scene::correspond(f, fb, g, other, eta)) return true;
  }
  return false;
}

// compare's steps over one dynamic run, its static run and η; each adds its counts and notes to `c`.
struct Comparer {
  const ScenarioResult& dyn;
  const ScenarioResult& stat;
  const scene::CorrespondenceParams& eta;
  Comparison c;

  struct SideCounts {
    std::size_t matched = 0, unmatched = 0, residual = 0;
  };

  // The working surface is known (paper 3.2); a present object's face is f(h) of a validated hypothesis.
  bool explained(const brep::Face& f, const brep::BRep& b) const {
    if (f.working_surface) return true;
    for (const auto& p : dyn.present) {
      if (matchesAny(f, b, p.faces_world, eta)) return true;
    }
    return false;
  }

  // Notes name a face's owner by the bookkeeping of the run that made it.
  std::string describe(const char* side, const brep::Face& f, const ScenarioResult& run) const {
    const auto it = run.world_origins.find(f.id);
    const std::string owner = it == run.world_origins.end() ? "no single owner (mixed or unrecorded)"
                                                            : placementName(it->second, run.history);
    return fmt::format("{} face {} ({:.4f} m², normal ({:.2f}, {:.2f}, {:.2f}), centroid ({:.3f}, {:.3f}, {:.3f})): {}",
                       side, f.id, f.area_m2, f.plane.normal.x(), f.plane.normal.y(), f.plane.normal.z(),
                       f.centroid.x(), f.centroid.y(), f.centroid.z(), owner);
  }

  // The paper's metric (section 4.1) for one run's world: η-matches in the other world, and the
  // residual, the unmatched faces that neither the table nor a validated hypothesis (the present
  // objects at their true poses) explains. It is what is measured, so η stays.
  SideCounts matchSide(const char* side, const ScenarioResult& run, const brep::BRep& other) {
    SideCounts n;
    const brep::BRep& b = run.world;
    for (const auto& f : b.faces()) {
      if (matchesAny(f, b, other, eta)) {
        ++n.matched;
      } else {
        ++n.unmatched;
        if (!explained(f, b)) {
          ++n.residual;
          c.notes.push_back(fmt::format("{}: residual {}", dyn.name, describe(side, f, run)));
        }
      }
    }
    return n;
  }

  void matchWorlds() {
    const SideCounts d = matchSide("dynamic", dyn, stat.world);
    const SideCounts s = matchSide("static", stat, dyn.world);
    c.matched_dynamic = d.matched;
    c.unmatched_dynamic = d.unmatched;
    c.residual_dynamic = d.residual;
    c.matched_static = s.matched;
    c.unmatched_static = s.unmatched;
    c.residual_static = s.residual;
    c.residual = c.residual_dynamic + c.residual_static;
  }

  // Against the truth, by the bookkeeping: ghosts (dynamic faces of things not in the final scene;
  // the static run's scene has no arm, so the arm's faces are ghosts) and faces of no single owner.
  void judgeOwners() {
    for (const auto& f : dyn.world.faces()) {
      const auto it = dyn.world_origins.find(f.id);
      if (it == dyn.world_origins.end()) {
        ++c.unexplained_faces;
        c.notes.push_back(fmt::format("{}: unattributed {}", dyn.name, describe("dynamic", f, dyn)));
      } else if (!inFinalScene(it->second, dyn.present)) {
        ++c.ghost_faces;
        c.notes.push_back(fmt::format("{}: ghost {}", dyn.name, describe("dynamic", f, dyn)));
      }
    }
  }

  // The false removals of every view of the dynamic run, and the deletions nobody could judge.
  void listDeletions() {
    for (const auto& v : dyn.views) {
      for (const auto& fr : v.false_removals) {
        ++c.false_removals;
        c.notes.push_back(fmt::format(
            "{}: false removal in view {} ({}): world face {} of {}: {:.4f} m², rule {}{}", dyn.name, v.view, v.label,
            fr.face, fr.owner, fr.area_m2, fr.rule,
            fr.share < kOwnerPixelShareMin ? fmt::format(", owner of {:.0f} % of its pixels", 100 * fr.share) : ""));
      }
      c.unrecorded_deletions += v.unrecorded_deletions.size();
      for (brep::FaceId id : v.unrecorded_deletions)
        c.notes.push_back(
            fmt::format("{}: deletion in view {} ({}) of world face {} without an origin record: not judged", dyn.name,
                        v.view, v.label, id));
    }
  }

  // Missing faces are η between the worlds, like the residual (the paper's kind of comparison): a face
  // the dynamic world lacks has no origin record to look up. On the way, the faces of the truth each
  // world found, which need no reference.
  void findMissingFaces() {
    const brep::BRep& D = dyn.world;
    const brep::BRep& S = stat.world;
    for (const auto& p : dyn.present) {
      for (const auto& g : p.faces_world.faces()) {
        bool in_static = false, in_dynamic = false;
        for (const auto& f : S.faces())
          in_static = in_static || (maybe(f, g, eta) && scene::correspond(f, S, g, p.faces_world, eta));
        for (const auto& f : D.faces())
          in_dynamic = in_dynamic || (maybe(f, g, eta) && scene::correspond(f, D, g, p.faces_world, eta));
        c.found_static += in_static ? 1 : 0;
        c.found_dynamic += in_dynamic ? 1 : 0;
        if (in_static && !in_dynamic) {
          ++c.missing_faces;
          c.notes.push_back(
              fmt::format("{}: missing face {} of {} ({}, {:.4f} m²): in the static run, not in the dynamic one",
                          dyn.name, g.id, p.object, p.model, g.area_m2));
        }
      }
    }
  }
};

}  // namespace

Comparison compare(const ScenarioResult& dyn, const ScenarioResult& stat, const scene::CorrespondenceParams& eta) {
  Comparer cmp{dyn, stat, eta, {}};
  cmp.c.dynamic_faces = dyn.world.faces().size();
  cmp.c.static_faces = stat.world.faces().size();
  cmp.matchWorlds();
  cmp.judgeOwners();
  cmp.listDeletions();
  cmp.findMissingFaces();
  return cmp.c;
}

Percentiles percentiles(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) {
    const std::size_t i = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1;
    return v[std::min(v.size() - 1, i)];
  };
  const std::size_t n = v.size();
  const double median = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  return {median, at(0.95)};
}

namespace {

nlohmann::json comparisonJson(const Comparison& c) {
  return {{"dynamic_faces", c.dynamic_faces},
          {"static_faces", c.static_faces},
          {"matched_dynamic", c.matched_dynamic},
          {"matched_static", c.matched_static},
          {"unmatched_dynamic", c.unmatched_dynamic},
          {"unmatched_static", c.unmatched_static},
          {"residual", c.residual},
          {"residual_dynamic", c.residual_dynamic},
          {"residual_static", c.residual_static},
          {"ghost_faces", c.ghost_faces},
          {"missing_faces", c.missing_faces},
          {"unexplained_faces", c.unexplained_faces},
          {"false_removals", c.false_removals},
          {"unrecorded_deletions", c.unrecorded_deletions},
          {"found_dynamic", c.found_dynamic},
          {"found_static", c.found_static},
          {"their_dynamic_residual", c.their_dynamic_residual},
          {"their_dynamic_missing", c.their_dynamic_missing},
          {"our_dynamic_residual", c.our_dynamic_residual},
          {"our_dynamic_missing", c.our_dynamic_missing},
          {"their_found_dynamic", c.their_found_dynamic},
          {"their_found_static", c.their_found_static},
          {"their_own_residual", c.their_own_residual},
          {"their_own_missing", c.their_own_missing}};
}

nlohmann::json timingsJson(const std::map<std::string, std::vector<double>>& stage_ms) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [stage, v] : stage_ms) {
    const Percentiles p = percentiles(v);
    j[stage] = {{"median", p.median}, {"p95", p.p95}, {"views", v.size()}};
  }
  return j;
}

// Views used and views until recognised over the runs that finished.
nlohmann::json viewsJson(const EvaluationResult& e) {
  std::vector<double> used;
  for (const auto& r : e.runs) {
    if (r.error.empty()) used.push_back(static_cast<double>(r.views));
  }
  const detail::UntilRecognised until = detail::untilRecognised(e);
  const Percentiles u = percentiles(used), r = percentiles(until.views);
  return {{"used", {{"median", u.median}, {"p95", u.p95}, {"sum", std::accumulate(used.begin(), used.end(), 0.0)}}},
          {"until_recognised",
           {{"median", r.median},
            {"p95", r.p95},
            {"runs", until.views.size()},
            {"never", until.never},
            {"never_without_curved", until.never_polyhedral}}}};
}

}  // namespace

nlohmann::json EvaluationResult::toJson() const {
  nlohmann::json j;
  j["format"] = "facet.eval/1";
  j["protocol"] = protocol;
  j["views"] = viewsJson(*this);
  j["seeds"] = seeds;
  j["sensor"] = sensor;
  j["failed_runs"] = errors;
  j["recognizer"] = std::string(recognizerName(recognizer));
  std::map<std::string, Comparison> per_scene;
  std::map<std::string, RecognitionScore> per_scene_recognition;
  std::map<std::string, PoseErrorSummary> per_scene_pose;
  std::map<std::string, nlohmann::json> per_seed;
  for (const auto& r : runs) {
    per_scene[r.scene] += r.comparison;
    per_scene_recognition[r.scene] += r.recognition;
    per_scene_pose[r.scene] += r.pose_error;
    nlohmann::json one = comparisonJson(r.comparison);
    one["recognition"] = recognitionJson(r.recognition);
    one["seed"] = r.seed;
    one["seconds"] = r.seconds;
    one["views"] = r.views;
    const auto orNull = [](const std::optional<std::size_t>& v) {
      return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
    };
    one["views_until_recognised"] = orNull(r.views_until_recognised);
    one["views_until_polyhedral_recognised"] = orNull(r.views_until_polyhedral_recognised);
    one["pose_error"] = poseErrorJson(r.pose_error);
    if (!r.error.empty()) one["error"] = r.error;
    per_seed[r.scene].push_back(one);
  }
  j["scenes"] = nlohmann::json::object();
  for (const auto& [name, c] : per_scene) {
    nlohmann::json js = comparisonJson(c);
    js["recognition"] = recognitionJson(per_scene_recognition[name]);
    js["pose_error"] = poseErrorJson(per_scene_pose[name]);
    js["per_seed"] = per_seed[name];
    j["scenes"][name] = js;
  }
  j["total"] = comparisonJson(total);
  j["recognition"] = recognitionJson(recognition);
  j["pose_error"] = poseErrorJson(pose_error);
  nlohmann::json mean = nlohmann::json::object();
  const nlohmann::json totals = comparisonJson(total);
  for (auto it = totals.begin(); it != totals.end(); ++it)
    mean[it.key()] = seeds ? it->get<double>() / static_cast<double>(seeds) : 0.0;
  j["mean_per_seed"] = mean;
  j["timings_ms"] = timingsJson(stage_ms);
  j["notes"] = total.notes;
  return j;
}

std::span<const PaperRow> paperRows() {
  static const PaperRow kRows[] = {
      {"faces, dynamic / static", "126 / 120", "dynamic_faces", &Comparison::dynamic_faces, "static_faces",
       &Comparison::static_faces},
      {"faces with an eta-match in the other", "97 / 98", "matched_dynamic", &Comparison::matched_dynamic,
       "matched_static", &Comparison::matched_static},
      {"faces without one", "29 / 28", "unmatched_dynamic", &Comparison::unmatched_dynamic, "unmatched_static",
       &Comparison::unmatched_static},
      {"left after the validated hypotheses", "1", "residual", &Comparison::residual},
      {"ghost faces (objects/arm no longer there)", "n/a", "ghost_faces", &Comparison::ghost_faces},
      {"missing faces (static has them, dynamic not)", "n/a", "missing_faces", &Comparison::missing_faces},
      {"false removals (unchanged faces deleted)", "n/a", "false_removals", &Comparison::false_removals},
      {"faces of present objects found, dyn. / static", "n/a", "found_dynamic", &Comparison::found_dynamic,
       "found_static", &Comparison::found_static}};
  return kRows;
}

std::vector<std::string> evaluationFailures(const EvaluationResult& e) {
  std::vector<std::string> out;
  const std::string who = fmt::format("{} ({})", e.protocol, recognizerName(e.recognizer));
  if (e.errors > 0) {
    std::string first;
    for (const auto& r : e.runs) {
      if (!r.error.empty()) {
        first = fmt::format("{} seed {}: {}", r.scene, r.seed, r.error);
        break;
      }
    }
    out.push_back(fmt::format("{}: {} run{} failed (first: {})", who, e.errors, e.errors == 1 ? "" : "s", first));
  }
  if (e.total.false_removals > 0)
    out.push_back(
        fmt::format("{}: {} false removal{}", who, e.total.false_removals, e.total.false_removals == 1 ? "" : "s"));
  if (e.total.unrecorded_deletions > 0)
    out.push_back(fmt::format("{}: {} deletion{} without an origin record", who, e.total.unrecorded_deletions,
                              e.total.unrecorded_deletions == 1 ? "" : "s"));
  return out;
}

EvaluationVerdict evaluationVerdict(const EvaluationResult& e) {
  if (!evaluationFailures(e).empty()) return EvaluationVerdict::kFail;
  return e.total.residual == 0 && e.total.ghost_faces == 0 ? EvaluationVerdict::kPass : EvaluationVerdict::kGoal;
}

const char* toString(EvaluationVerdict verdict) {
  switch (verdict) {
    case EvaluationVerdict::kPass:
      return "PASS";
    case EvaluationVerdict::kGoal:
      return "GOAL";
    case EvaluationVerdict::kFail:
      return "FAIL";
  }
  return "?";
}

std::string detail::paperCell(const PaperRow& row, const EvaluationResult& e, const char* sep, const char* suffix) {
  const auto meanPerSeed = [](const EvaluationResult& r, std::size_t v) {
    return static_cast<double>(v) / static_cast<double>(r.seeds ? r.seeds : 1);
  };
  const Comparison& t = e.total;
  if (row.figure_static)
    return fmt::format("{:.1f} / {:.1f}", meanPerSeed(e, t.*row.figure), meanPerSeed(e, t.*row.figure_static));
  return fmt::format("{:.1f}{}({}{})", meanPerSeed(e, t.*row.figure), sep, t.*row.figure, suffix);
}

std::string paperTable(const EvaluationResult& r) {
  std::string s;
  s += fmt::format("{:<44} {:>11}   {}\n", "", "paper",
                   fmt::format("ours (mean of {} seed{})", r.seeds, r.seeds == 1 ? "" : "s"));
  for (const PaperRow& row : paperRows())
    s += fmt::format("{:<44} {:>11}   {}\n", row.label, row.paper, detail::paperCell(row, r, "  ", " in all runs"));
  s += fmt::format("recognition ({}) over every view of the dynamic runs: {}\n", recognizerName(r.recognizer),
                   describeRecognition(r.recognition));
  return s;
}

std::string paperTable(const EvaluationResult& r, const EvaluationResult& o) {
  const std::string a(recognizerName(r.recognizer)), b(recognizerName(o.recognizer));
  std::string s;
  s += fmt::format("{:<44} {:>11}   {:>15}   {:>15}\n",
                   fmt::format("mean of {} seed{} (all runs)", r.seeds, r.seeds == 1 ? "" : "s"), "paper",
                   "recognizer " + a, "recognizer " + b);
  for (const PaperRow& row : paperRows()) {
    s += fmt::format("{:<44} {:>11}   {:>15}   {:>15}\n", row.label, row.paper, detail::paperCell(row, r, " ", ""),
                     detail::paperCell(row, o, " ", ""));
  }
  s += fmt::format("{:<44} {:>11}   {:>15}   {:>15}\n", "failed runs", "", r.errors, o.errors);
  s += fmt::format("recognition over every view of the dynamic runs:\n");
  for (const EvaluationResult* e : {&r, &o})
    s += fmt::format("  {:<8} {}\n", recognizerName(e->recognizer), describeRecognition(e->recognition));
  return s;
}

namespace {

// The evaluation's stage times: every view of both runs; the planner's time of the planned views.
void collectTimings(const ScenarioResult& run, std::map<std::string, std::vector<double>>& stage_ms) {
  for (const auto& v : run.views) {
    stage_ms["capture"].push_back(v.timings.capture_ms);
    stage_ms["reconstruct"].push_back(v.timings.reconstruct_ms);
    stage_ms["project"].push_back(v.timings.project_ms);
    stage_ms["classify"].push_back(v.timings.classify_ms);
    stage_ms["update"].push_back(v.timings.update_ms);
    stage_ms["recognize"].push_back(v.timings.recognize_ms);
    stage_ms["pipeline"].push_back(v.timings.pipeline_ms);
    if (v.planned && !v.planned->random) stage_ms["plan"].push_back(v.planned->planMs());
  }
}

std::filesystem::path worldFile(const std::filesystem::path& dir, const std::string& scene, std::uint64_t seed,
                                const char* run) {
  return dir / fmt::format("{}_seed{}_{}.json", scene, seed, run);
}

// The η-based figures of a dynamic world against a static one; `origins` names the dynamic world's
// owners where known (another revision's worlds have none: their face IDs are theirs).
Comparison compareWorlds(const ScenarioResult& run, const brep::BRep& dynamic_world,
                         const std::map<brep::FaceId, FaceOwner>& origins, const brep::BRep& static_world,
                         const scene::CorrespondenceParams& eta) {
  ScenarioResult d, s;
  d.name = s.name = run.name;
  d.present = s.present = run.present;
  d.history = s.history = run.history;
  d.world = dynamic_world;
  d.world_origins = origins;
  s.world = static_world;
  return compare(d, s, eta);
}

// Saves the run's final worlds, and compares them with another revision's worlds of the same run:
// each revision's dynamic world against the other's static one, so that both are judged against the
// same reference (the static run is a reference only as good as the revision that made it).
void exchangeWorlds(const EvaluationWorlds& worlds, const std::string& scene, std::uint64_t seed,
                    const ScenarioResult& dyn, const ScenarioResult& stat, const scene::CorrespondenceParams& eta,
                    Comparison& c) {
  if (!worlds.save_dir.empty()) {
    std::filesystem::create_directories(worlds.save_dir);
    brep::save(dyn.world, worldFile(worlds.save_dir, scene, seed, "dynamic"));
    brep::save(stat.world, worldFile(worlds.save_dir, scene, seed, "static"));
  }
  if (worlds.against_dir.empty()) return;
  const brep::BRep their_dynamic = brep::load(worldFile(worlds.against_dir, scene, seed, "dynamic"));
  const brep::BRep their_static = brep::load(worldFile(worlds.against_dir, scene, seed, "static"));
  const Comparison theirs = compareWorlds(dyn, their_dynamic, {}, stat.world, eta);
  const Comparison ours = compareWorlds(dyn, dyn.world, dyn.world_origins, their_static, eta);
  const Comparison their_own = compareWorlds(dyn, their_dynamic, {}, their_static, eta);
  c.their_own_residual = their_own.residual;
  c.their_own_missing = their_own.missing_faces;
  c.their_dynamic_residual = theirs.residual;
  c.their_dynamic_missing = theirs.missing_faces;
  c.their_found_dynamic = theirs.found_dynamic;
  c.our_dynamic_residual = ours.residual;
  c.our_dynamic_missing = ours.missing_faces;
  c.their_found_static = ours.found_static;
}

// A run that threw counts nothing but its note.
void recordFailure(EvaluationResult& out, SceneEvaluation& e, const std::string& what) {
  e.error = what;
  e.comparison.notes.push_back(fmt::format("seed {}: {}: run failed: {}", e.seed, e.scene, e.error));
  out.total.notes.push_back(e.comparison.notes.back());
  ++out.errors;
}

}  // namespace

EvaluationResult detail::evaluateWith(
    Runner& runner, const std::vector<Scenario>& scenes, const std::vector<std::uint64_t>& seeds, const RunPair& runs,
    const std::function<void(const SceneEvaluation&, std::size_t, std::size_t)>& progress,
    const EvaluationWorlds& worlds) {
  EvaluationResult out;
  out.seeds = seeds.size();
  out.sensor = runner.params().sensor.name;
  out.recognizer = runner.params().recognizer;
  const std::uint64_t saved_seed = runner.params().seed;
  const std::size_t total = scenes.size() * seeds.size();
  for (std::uint64_t seed : seeds) {
    for (const auto& scene : scenes) {
      const auto t0 = Clock::now();
      runner.params().seed = seed;
      SceneEvaluation e;
      e.scene = scene.name;
      e.seed = seed;
      std::pair<ScenarioResult, ScenarioResult> both;
      try {
        both = runs(scene);
      } catch (const Error& err) {
        recordFailure(out, e, err.what());
      }
      if (e.error.empty()) {
        const auto& [dyn, stat] = both;
        e.comparison = compare(dyn, stat, runner.params().change.eta);
        if (worlds.active())
          exchangeWorlds(worlds, scene.name, seed, dyn, stat, runner.params().change.eta, e.comparison);
        e.recognition = dyn.recognition();
        e.views = dyn.views.size();
        e.views_until_recognised = viewsUntilRecognised(dyn, scene);
        e.views_until_polyhedral_recognised = viewsUntilRecognised(dyn, scene, Curved::kLeftOut);
        e.pose_error = dyn.pose_error;
        out.pose_error += e.pose_error;
        for (auto& note : e.comparison.notes) note = fmt::format("seed {}: {}", seed, note);
        for (const auto* run : {&dyn, &stat}) collectTimings(*run, out.stage_ms);
        out.total += e.comparison;
        out.recognition += e.recognition;
      }
      e.seconds = msSince(t0) / 1000.0;
      out.runs.push_back(e);
      if (progress) progress(out.runs.back(), out.runs.size(), total);
    }
  }
  runner.params().seed = saved_seed;
  return out;
}

EvaluationResult evaluate(Runner& runner, const std::vector<Scenario>& scenes, const std::vector<std::uint64_t>& seeds,
                          const std::function<void(const SceneEvaluation&, std::size_t, std::size_t)>& progress,
                          const EvaluationWorlds& worlds) {
  if (!worlds.against_dir.empty()) {  // refused before the first run, not after it
    for (const auto& scene : scenes) {
      for (std::uint64_t seed : seeds) {
        for (const char* run : {"dynamic", "static"}) {
          const auto file = worldFile(worlds.against_dir, scene.name, seed, run);
          if (!std::filesystem::is_regular_file(file)) {
            throw Error(
                fmt::format("eval: {} is missing: --against needs the worlds of every scene and seed (--save-worlds)",
                            file.string()),
                ErrorCode::kInvalidFile);
          }
        }
      }
    }
  }
  const detail::RunPair fixed = [&](const Scenario& scene) {
    return std::pair{runner.run(scene), runner.runStatic(scene)};
  };
  EvaluationResult out = detail::evaluateWith(runner, scenes, seeds, fixed, progress, worlds);
  out.protocol = "fixed";
  return out;
}

detail::UntilRecognised detail::untilRecognised(const EvaluationResult& e) {
  UntilRecognised out;
  for (const auto& r : e.runs) {
    if (!r.error.empty()) continue;
    out.never_polyhedral += r.views_until_polyhedral_recognised ? 0 : 1;
    if (r.views_until_recognised)
      out.views.push_back(static_cast<double>(*r.views_until_recognised));
    else
      ++out.never;
  }
  return out;
}

std::optional<std::size_t> viewsUntilRecognised(const ScenarioResult& run, const Scenario& scenario, Curved curved) {
  std::size_t last_change = 0;
  for (std::size_t k = 0; k < scenario.views.size(); ++k) {
    if (!scenario.views[k].changes.empty()) last_change = k;
  }
  for (std::size_t k = last_change; k < run.views.size(); ++k) {
    const RecognitionScore& r = run.views[k].recognition;
    const std::size_t left_out = curved == Curved::kLeftOut ? r.present_curved : 0;
    const std::size_t claimed_out = curved == Curved::kLeftOut ? r.claimed_curved : 0;
    if (r.found + r.found_early - claimed_out == r.present - left_out) return k + 1;
  }
  return std::nullopt;
}

}  // namespace facet::sim
