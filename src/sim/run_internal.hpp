#pragma once
// Internal to sim: what run.cpp (the scenario loop), explore.cpp (the planner in that loop) and
// evaluation.cpp (the evaluation over scenes and seeds) share. Runner::Impl lives here so that both
// run.cpp and explore.cpp implement Runner's members.
#include <facet/nbv/planner.hpp>
#include <facet/sim/run.hpp>
#include <facet/tracker/tracker.hpp>

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace facet::sim::detail {

std::uint64_t mix(std::uint64_t a, std::uint64_t b);

// The stage timer of the scenario loop and the evaluation: milliseconds since `t`.
using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t);

// What poseError needs of a model, computed once per model and Runner (symmetryGroup is not cheap).
struct ModelFrame {
  std::vector<Eigen::Isometry3d> symmetries;
  Eigen::Vector3d reference = Eigen::Vector3d::Zero();  // vertex centroid, fixed by every symmetry
};

class ModelFrames {
 public:
  explicit ModelFrames(const brep::ObjectDatabase& database) : database_(database) {}
  // nullptr for a model the database does not hold.
  const ModelFrame* find(const std::string& model);
  // A curved model (ObjectModel::curved) of the database.
  bool curved(const std::string& model) const {
    const brep::ObjectModel* m = database_.find(model);
    return m != nullptr && m->curved;
  }

 private:
  const brep::ObjectDatabase& database_;
  std::map<std::string, ModelFrame> frames_;
};

// What a view source sees of the run when it picks the next view.
struct RunSoFar {
  const SceneTracker& tracker;
  const std::vector<scene::Hypothesis>& hypotheses;  // the recogniser's after the last view (either kind)
  RecognizerKind recognizer;
  const std::vector<ViewResult>& views;  // taken so far
};

struct NextView {
  ViewSpec spec;                       // pose, label, the changes made before it, its expectation
  std::optional<PlannedView> planned;  // how it was chosen, when not listed in the scenario
};

// Where a scenario run's views come from: the scenario's list (run) or a planner (explore).
class ViewSource {
 public:
  virtual ~ViewSource() = default;
  // View k (k views taken so far), or none: the run ends.
  virtual std::optional<NextView> next(std::size_t k, const RunSoFar& run) = 0;
  // After each view's update (the last of run.views).
  virtual void taken(const RunSoFar& run) { (void)run; }
  // Why the run ended (ScenarioResult::stopped).
  virtual std::string stopReason() const { return {}; }
};

// The robot of a run: the calibration's, with the scenario's base where it gives one.
RobotSetup robotFor(const RunParams& params, const Scenario& scenario);

struct RunnerImplBase {
  RunParams params;
  brep::ObjectDatabase database;
  SimulatedN10 sensor;
  ModelFrames frames{database};  // the models' symmetries for the recognition score, kept between runs
  // explore: the planner's projector (made on first use) and the candidates per robot, table,
  // limits and candidate parameters (reachableCandidates solves the arm's IK for each).
  std::unique_ptr<gpu::Projector> planner_projector;
  std::map<std::string, std::vector<nbv::Candidate>> candidates;
  // The robot's errors per seed, parameters and robot (each runs a hand-eye calibration), so the
  // dynamic and the static run of a seed share one robot, as on a real cell.
  std::map<std::string, PoseErrorModel> pose_models;
  const PoseErrorModel& poseModel(const PoseErrorParams& pose_error, const RobotSetup& robot);

  RunnerImplBase(RunParams p, brep::ObjectDatabase db);
  // One run of `scenario` with views from `source`; the static run starts from the final scene.
  ScenarioResult run(const Scenario& scenario, bool static_run, ViewSource& source);
};

// Both runs of a scene (dynamic, static) under the runner's current seed.
using RunPair = std::function<std::pair<ScenarioResult, ScenarioResult>(const Scenario& scene)>;
// The evaluation loop of evaluate and evaluateExplore: for each seed and scene, both runs, compared.
EvaluationResult evaluateWith(Runner& runner, const std::vector<Scenario>& scenes,
                              const std::vector<std::uint64_t>& seeds, const RunPair& runs,
                              const std::function<void(const SceneEvaluation&, std::size_t, std::size_t)>& progress,
                              const EvaluationWorlds& worlds = {});

/// Over the runs that finished: the views each took until every object was recognised (those that got
/// there), how many never got there, and how many never recognised every polyhedral object.
struct UntilRecognised {
  std::vector<double> views;
  std::size_t never = 0, never_polyhedral = 0;
};
UntilRecognised untilRecognised(const EvaluationResult& e);

/// One row's figures of one evaluation (paperRows): "mean / mean" for a pair, else
/// "mean<sep>(count<suffix>)", means per seed.
std::string paperCell(const PaperRow& row, const EvaluationResult& e, const char* sep, const char* suffix);

}  // namespace facet::sim::detail

namespace facet::sim {

struct Runner::Impl : detail::RunnerImplBase {
  using RunnerImplBase::RunnerImplBase;
};

}  // namespace facet::sim
