// The view planner in the scenario loop (Runner::explore): the first view as listed, every later
// one the planner's pick or the random baseline's draw among the same reachable candidates; the
// evaluation of explored runs beside the fixed ones, and the table that compares the protocols.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <numeric>
#include <random>
#include <set>

#include "facet/core/error.hpp"
#include "facet/sim/run.hpp"
#include "sim/run_internal.hpp"

namespace facet::sim {
namespace {

// The candidates depend on the arm, where it stands, the table, the sensor's range and the
// candidate parameters; everything that changes them is in the key.
std::string candidateKey(const RobotSetup& robot, const TableSpec& table, const sensor::SensorLimits& limits,
                         const nbv::CandidateParams& p) {
  const auto m = [](const Eigen::Isometry3d& T) {
    std::string out;
    for (Eigen::Index k = 0; k < 16; ++k) out += fmt::format("{},", T.matrix()(k));
    return out;
  };
  std::string joints;
  for (const auto& j : robot.robot.joints)
    joints +=
        fmt::format("{},{},{},{},{},{};", j.a_m, j.d_m, j.alpha_rad, j.theta_offset_rad, j.q_min_rad, j.q_max_rad);
  return fmt::format("{}|{}|{}|{}|{},{}|{},{}|{},{},{},{},{},{},{},{}", joints, m(robot.T_world_base),
                     m(robot.T_flange_cam), robot.min_camera_height_m, table.size_x_m, table.size_y_m,
                     limits.range_min_m, limits.range_max_m, p.count, p.height_min_m, p.height_max_m, p.tilt_min_deg,
                     p.tilt_max_deg, p.target_grid, p.target_margin_m, p.seed);
}

// The oracle's hypotheses as the planner reads recognitions: the world faces a placed model
// explains are those η-corresponding to one of its faces (the facet recogniser lists its own), and
// its views are those in which the oracle reported it (its ids are stable per placement), so the
// planner's confidence rule (PlannerParams::confident_views) applies to it as to the tracker's.
std::vector<recog::Recognition> recognitionsOf(const std::vector<scene::Hypothesis>& hypotheses,
                                               const brep::BRep& world, const brep::ObjectDatabase& database,
                                               const scene::CorrespondenceParams& eta,
                                               const std::map<std::uint32_t, int>& views_of) {
  std::vector<recog::Recognition> out;
  for (const auto& h : hypotheses) {
    recog::Recognition r;
    r.hypothesis = h;
    const auto it = views_of.find(h.id);
    r.views = it == views_of.end() ? 1 : it->second;
    if (const brep::ObjectModel* m = database.find(h.model)) {
      const brep::BRep placed = m->brep.transformed(h.T_world_model);
      for (const auto& f : world.faces()) {
        if (f.working_surface) continue;
        const bool explained = std::any_of(placed.faces().begin(), placed.faces().end(), [&](const brep::Face& g) {
          return f.plane.normal.dot(g.plane.normal) >= std::cos(eta.normal_angle_max_rad) &&
                 scene::correspond(f, world, g, placed, eta);
        });
        if (explained) r.explained_faces.push_back(f.id);
      }
    }
    out.push_back(std::move(r));
  }
  return out;
}

// The random static run's draws are a stream apart from the dynamic run's.
constexpr std::uint64_t kStaticDrawStream = 77;

// The views of an exploration after the first: the planner's (kPlanned) or drawn (kRandom). The
// scenario's changes for view k go with the k-th view; the run ends at the budget, or when the
// plan says stop once no change is left to make.
class ExploredViews : public detail::ViewSource {
 public:
  ExploredViews(const Scenario& scenario, const ExploreParams& params, bool static_run,
                const std::vector<nbv::Candidate>& candidates, detail::RunnerImplBase& runner,
                gpu::Projector* projector)
      : scenario_(scenario),
        params_(params),
        candidates_(candidates),
        runner_(runner),
        rng_(randomSeed(scenario, params, runner.params.seed, static_run)) {
    if (!static_run) last_change_ = lastChange(scenario);
    if (projector)
      planner_.emplace(params.planner, candidates, detail::robotFor(runner.params, scenario),
                       runner.params.sensor.sensor, *projector);
  }

  std::optional<detail::NextView> next(std::size_t k, const detail::RunSoFar& run) override {
    world_before_ = run.tracker.world();  // what the next update starts from, for observe
    if (k == 0) return detail::NextView{scenario_.views.front(), std::nullopt};
    if (k >= params_.budget) {
      stopped_ = fmt::format("view budget of {} reached", params_.budget);
      return std::nullopt;
    }
    return params_.mode == ExploreMode::kRandom ? draw(k) : plan(k, run);
  }

  void taken(const detail::RunSoFar& run) override {
    if (run.recognizer == RecognizerKind::kOracle) {
      for (const auto& h : run.hypotheses) ++oracle_views_[h.id];
    }
    if (planner_) planner_->observe(world_before_, run.tracker.world(), run.views.back().T_world_cam_integrated);
    if (params_.on_view) params_.on_view(run.views.back(), run.tracker.world());
  }

  std::string stopReason() const override { return stopped_; }

 private:
  // The static run draws views of its own, as the planned static run plans its own.
  static std::uint64_t randomSeed(const Scenario& scenario, const ExploreParams& params, std::uint64_t run_seed,
                                  bool static_run) {
    const std::uint64_t seed =
        detail::mix(detail::mix(run_seed, params.random_seed), std::hash<std::string>{}(scenario.name));
    return static_run ? detail::mix(seed, kStaticDrawStream) : seed;
  }

  static std::optional<std::size_t> lastChange(const Scenario& scenario) {
    std::optional<std::size_t> last;
    for (std::size_t k = 0; k < scenario.views.size(); ++k) {
      if (!scenario.views[k].changes.empty()) last = k;
    }
    return last;
  }

  bool changesLeft(std::size_t k) const { return last_change_ && k <= *last_change_; }

  // The k-th view at candidate `c`, with the changes the scenario lists for view k.
  detail::NextView viewAt(std::size_t k, std::size_t c, PlannedView planned) const {
    detail::NextView v;
    v.spec.label = candidates_[c].label;
    v.spec.q_rad = candidates_[c].q_rad;
    if (k < scenario_.views.size()) v.spec.changes = scenario_.views[k].changes;
    planned.candidate = candidates_[c].label;
    planned.candidate_index = c;
    v.planned = std::move(planned);
    return v;
  }

  // The random baseline: a candidate not taken yet (any, once every one was).
  detail::NextView draw(std::size_t k) {
    if (drawn_.size() == candidates_.size()) drawn_.clear();
    std::vector<std::size_t> left;
    for (std::size_t c = 0; c < candidates_.size(); ++c) {
      if (!drawn_.contains(c)) left.push_back(c);
    }
    const std::size_t c = left[std::uniform_int_distribution<std::size_t>(0, left.size() - 1)(rng_)];
    drawn_.insert(c);
    PlannedView p;
    p.random = true;
    return viewAt(k, c, p);
  }

  std::optional<detail::NextView> plan(std::size_t k, const detail::RunSoFar& run) {
    const brep::BRep& world = run.tracker.world();
    const std::vector<recog::Recognition> oracle =
        run.recognizer == RecognizerKind::kOracle
            ? recognitionsOf(run.hypotheses, world, runner_.database, runner_.params.change.eta, oracle_views_)
            : std::vector<recog::Recognition>{};
    const auto& recognitions = run.recognizer == RecognizerKind::kOracle ? oracle : run.tracker.recognitions();
    const nbv::Plan plan = planner_->plan({world, recognitions, runner_.database, run.views.back().q_rad});
    if ((plan.stop || !plan.best) && !changesLeft(k)) {
      stopped_ =
          plan.best ? "planner: " + plan.reason : "planner: every candidate is excluded (too close to an object)";
      return std::nullopt;
    }
    PlannedView p = describe(plan);
    if (!plan.best) return repeatLast(k, run, std::move(p));
    p.terms = plan.scores[*plan.best];
    return viewAt(k, *plan.best, std::move(p));
  }

  static PlannedView describe(const nbv::Plan& plan) {
    PlannedView p;
    p.plan = plan;
    p.plan.scores.clear();  // one view's record keeps the summary, not 64 candidates' terms
    return p;
  }

  // No candidate may be taken but the scenario still changes: the last pose again, to see the change.
  detail::NextView repeatLast(std::size_t k, const detail::RunSoFar& run, PlannedView p) const {
    detail::NextView v;
    v.spec.label = "repeat";
    v.spec.q_rad = run.views.back().q_rad;
    if (k < scenario_.views.size()) v.spec.changes = scenario_.views[k].changes;
    p.candidate = "repeat";
    p.candidate_index = candidates_.size();
    p.plan.reason = "every candidate is excluded; the last view again for the scenario's changes";
    v.planned = std::move(p);
    return v;
  }

  const Scenario& scenario_;
  const ExploreParams& params_;
  const std::vector<nbv::Candidate>& candidates_;
  detail::RunnerImplBase& runner_;
  std::optional<nbv::Planner> planner_;
  std::optional<std::size_t> last_change_;
  std::mt19937_64 rng_;
  std::set<std::size_t> drawn_;
  brep::BRep world_before_;                    // the world before the view being taken
  std::map<std::uint32_t, int> oracle_views_;  // kOracle: views in which each hypothesis id was reported
  std::string stopped_;
};

// The budget must reach the last view with changes, which every exploration takes.
void checkBudget(const Scenario& scenario, const ExploreParams& params) {
  if (scenario.views.empty())
    throw Error(fmt::format("scenario {}: explore needs a first view", scenario.name), ErrorCode::kInvalidArgument);
  std::size_t needed = 1;
  for (std::size_t k = 0; k < scenario.views.size(); ++k) {
    if (!scenario.views[k].changes.empty()) needed = k + 1;
  }
  if (params.budget < needed)
    throw Error(
        fmt::format("scenario {}: explore budget {} is below the {} views the scenario's changes need (its view {} "
                    "has changes)",
                    scenario.name, params.budget, needed, needed - 1),
        ErrorCode::kInvalidArgument);
}

ScenarioResult exploreOnce(Runner& runner, detail::RunnerImplBase& impl, const Scenario& scenario,
                           const ExploreParams& params, bool static_run) {
  checkBudget(scenario, params);
  const auto& candidates = runner.candidates(scenario, params.candidates);
  if (params.mode == ExploreMode::kPlanned && !impl.planner_projector)
    impl.planner_projector = gpu::makeProjector(impl.params.projector);
  gpu::Projector* projector = params.mode == ExploreMode::kPlanned ? impl.planner_projector.get() : nullptr;
  ExploredViews views(scenario, params, static_run, candidates, impl, projector);
  return impl.run(scenario, static_run, views);
}

}  // namespace

std::string_view exploreModeName(ExploreMode mode) { return mode == ExploreMode::kRandom ? "random" : "planned"; }

const std::vector<nbv::Candidate>& Runner::candidates(const Scenario& scenario, const nbv::CandidateParams& params) {
  const RobotSetup robot = detail::robotFor(impl_->params, scenario);
  const sensor::SensorLimits& limits = impl_->params.sensor.sensor.limits;
  const std::string key = candidateKey(robot, scenario.table, limits, params);
  auto it = impl_->candidates.find(key);
  if (it == impl_->candidates.end()) {
    const brep::BRep table = brep::BRep::build({tableFace(scenario.table)});
    it = impl_->candidates.emplace(key, nbv::reachableCandidates(robot, table, limits, params)).first;
  }
  return it->second;
}

ScenarioResult Runner::explore(const Scenario& scenario, const ExploreParams& params) {
  return exploreOnce(*this, *impl_, scenario, params, false);
}

ScenarioResult Runner::exploreStatic(const Scenario& scenario, const ExploreParams& params) {
  return exploreOnce(*this, *impl_, scenario, params, true);
}

EvaluationResult evaluateExplore(Runner& runner, const std::vector<Scenario>& scenes,
                                 const std::vector<std::uint64_t>& seeds, const ExploreParams& params,
                                 const std::function<void(const SceneEvaluation&, std::size_t, std::size_t)>& progress,
                                 const EvaluationResult* match) {
  const detail::RunPair explored = [&](const Scenario& scene) {
    ExploreParams p = params;
    if (match) {
      for (const auto& r : match->runs) {
        if (r.scene == scene.name && r.seed == runner.params().seed && r.error.empty()) p.budget = r.views;
      }
    }
    ScenarioResult dyn = runner.explore(scene, p);
    return std::pair{std::move(dyn), runner.exploreStatic(scene, p)};
  };
  EvaluationResult out = detail::evaluateWith(runner, scenes, seeds, explored, progress);
  out.protocol = std::string(exploreModeName(params.mode));
  return out;
}

namespace {

// One row: the label, the paper's figure, one cell per protocol.
std::string row(const char* label, const char* paper, const std::vector<std::string>& cells) {
  std::string s = fmt::format("{:<44} {:>11}", label, paper);
  for (const auto& c : cells) s += fmt::format("   {:>17}", c);
  return s + "\n";
}

std::vector<std::string> cells(const std::vector<const EvaluationResult*>& es,
                               const std::function<std::string(const EvaluationResult&)>& f) {
  std::vector<std::string> out;
  for (const auto* e : es) out.push_back(f(*e));
  return out;
}

// "7 (4..9)": median and range of the views the dynamic runs took.
std::string viewsUsed(const EvaluationResult& e) {
  std::vector<double> v;
  for (const auto& r : e.runs) {
    if (r.error.empty()) v.push_back(static_cast<double>(r.views));
  }
  if (v.empty()) return "-";
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  return fmt::format("{:.1f} ({:.0f}..{:.0f})",
                     std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size()), *lo, *hi);
}

// "5 (2 never; 1 without the curved)": median over the runs that got there, how many did not, and
// how many did not recognise every polyhedral object.
std::string viewsUntil(const EvaluationResult& e) {
  const detail::UntilRecognised u = detail::untilRecognised(e);
  return fmt::format("{} ({} never; {} without the curved)",
                     u.views.empty() ? std::string("-") : fmt::format("{:.1f}", percentiles(u.views).median), u.never,
                     u.never_polyhedral);
}

std::string planMs(const EvaluationResult& e) {
  const auto it = e.stage_ms.find("plan");
  if (it == e.stage_ms.end() || it->second.empty()) return "-";
  const Percentiles p = percentiles(it->second);
  return fmt::format("{:.0f} / {:.0f}", p.median, p.p95);
}

}  // namespace

std::string protocolTable(const std::vector<const EvaluationResult*>& es) {
  if (es.empty()) return {};
  const std::size_t seeds = es.front()->seeds;
  std::string s = row(fmt::format("mean of {} seed{} (all runs)", seeds, seeds == 1 ? "" : "s").c_str(), "paper",
                      cells(es, [](const EvaluationResult& e) { return "views " + e.protocol; }));
  for (const PaperRow& r : paperRows()) {
    s += row(r.label, r.paper, cells(es, [&](const EvaluationResult& e) { return detail::paperCell(r, e, " ", ""); }));
  }
  s += row("views per dynamic run, mean (min..max)", "", cells(es, viewsUsed));
  s += row("views until every object recognised, median", "", cells(es, viewsUntil));
  s += row("planning per view, ms median / p95", "", cells(es, planMs));
  s += row("failed runs", "", cells(es, [](const EvaluationResult& e) { return std::to_string(e.errors); }));
  s += fmt::format("recognition over every view of the dynamic runs:\n");
  for (const auto* e : es) s += fmt::format("  {:<8} {}\n", e->protocol, describeRecognition(e->recognition));
  return s;
}

}  // namespace facet::sim
